# Random torque-demand steps every 35 s (thesis section 3.7.1), seeded, straight in n_eng / tq_dem.
"""Random torque steps: the thesis's validation of torque tracking (section 3.7.1).

Every ``interval_s`` (35 s) a new torque demand is drawn uniformly from
``[tq_min_nm, tq_max_nm]`` and a new engine speed from ``[n_min_rpm, n_max_rpm]`` with a seeded
:class:`numpy.random.Generator`. The torque demand steps at once (that is what the controller
must track); the engine speed moves to its new value at ``speed_ramp_rpm_per_s``, as a
dynamometer in speed control does. There is no vehicle in this test, so the speed trace is NaN.

Examples
--------
>>> t, n, tq = random_steps(seed=1)
>>> float(t[-1]), bool(len(set(tq.round(6))) == 12)
(420.0, True)
>>> bool((random_steps(seed=1)[2] == tq).all())
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from importlib import resources

import numpy as np

from ..errors import UserInputError
from ..fileio import read_toml
from .resample import grid_10hz


@dataclass(frozen=True)
class RandomStepSettings:
    """Settings of the random torque-step test (``cycles/data/random_steps.toml``)."""

    interval_s: float
    """Time between two draws [s] (35 s in the thesis)."""
    steps: int
    """Number of torque demands drawn; the test lasts ``steps * interval_s``."""
    tq_min_nm: float
    """Lowest torque demand drawn [Nm]."""
    tq_max_nm: float
    """Highest torque demand drawn [Nm]."""
    n_min_rpm: float
    """Lowest engine speed drawn [rpm]."""
    n_max_rpm: float
    """Highest engine speed drawn [rpm]."""
    speed_ramp_rpm_per_s: float
    """Rate at which the dynamometer moves the engine to a new speed [rpm/s]."""


def load_settings() -> RandomStepSettings:
    """The shipped settings, checked (a broken data file is reported by field)."""
    ref = resources.files("dyncal_gen.cycles").joinpath("data").joinpath("random_steps.toml")
    with resources.as_file(ref) as real:
        data = read_toml(real)
    values = {}
    for f in fields(RandomStepSettings):
        raw = data.get(f.name)
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
            raise UserInputError(f"expected a finite number, got {raw!r}",
                                 source="random_steps.toml", field=f.name)
        values[f.name] = int(raw) if f.type in (int, "int") else float(raw)
    s = RandomStepSettings(**values)
    if s.steps < 1 or s.interval_s <= 0 or s.speed_ramp_rpm_per_s <= 0:
        raise UserInputError("expected steps >= 1, interval_s > 0 and speed_ramp_rpm_per_s > 0",
                             source="random_steps.toml")
    if not (s.tq_min_nm <= s.tq_max_nm and 0 < s.n_min_rpm <= s.n_max_rpm):
        raise UserInputError("expected tq_min_nm <= tq_max_nm and 0 < n_min_rpm <= n_max_rpm",
                             source="random_steps.toml")
    return s


def random_steps(seed: int = 0, settings: RandomStepSettings | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time [s], engine speed [rpm] and torque demand [Nm] of the random-step test at 10 Hz.

    Parameters
    ----------
    seed : int
        Seed of the :class:`numpy.random.Generator`; the same seed gives the same trace.
    settings : RandomStepSettings, optional
        Defaults to :func:`load_settings`.
    """
    s = settings or load_settings()
    rng = np.random.default_rng(seed)
    # Draw all torques first, then all speeds, so that changing the speed range never changes
    # the torque sequence of a seed.
    tq_levels = rng.uniform(s.tq_min_nm, s.tq_max_nm, size=s.steps)
    n_levels = rng.uniform(s.n_min_rpm, s.n_max_rpm, size=s.steps)
    t = grid_10hz(0.0, s.steps * s.interval_s)
    block = np.minimum((t / s.interval_s + 1e-9).astype(int), s.steps - 1)
    tq = tq_levels[block]
    # Speed: start at the first level, then ramp from the running speed to each new level.
    n = np.empty_like(t)
    n[0] = n_levels[0]
    dn_max = s.speed_ramp_rpm_per_s * (t[1] - t[0]) if t.size > 1 else 0.0
    for k in range(1, t.size):
        n[k] = n[k - 1] + np.clip(n_levels[block[k]] - n[k - 1], -dn_max, dn_max)
    return t, n, tq
