# The 10 Hz time grid every cycle is delivered on, and linear resampling onto it.
"""Resampling of speed traces onto the 10 Hz grid the testbed and the SIL run at.

Examples
--------
>>> import numpy as np
>>> t, v = resample_10hz(np.array([0.0, 1.0]), np.array([0.0, 10.0]))
>>> t.tolist()[:3], v.tolist()[:3]
([0.0, 0.1, 0.2], [0.0, 1.0, 2.0])
"""

from __future__ import annotations

import numpy as np

SAMPLE_RATE_HZ: int = 10
"""Samples per second of every cycle trace (0.1 s, the thesis's sampling time)."""

SAMPLE_TIME_S: float = 1.0 / SAMPLE_RATE_HZ
"""Sampling time in seconds."""


def grid_10hz(t_start: float, t_end: float) -> np.ndarray:
    """Time points ``t_start, t_start + 0.1, ...`` up to and including ``t_end`` (within 1 us).

    Times are formed as ``t_start + k / 10`` rather than by accumulating 0.1, so that the grid
    of a 1180 s cycle ends exactly on 1180.0.
    """
    n_steps = int(np.floor((t_end - t_start) * SAMPLE_RATE_HZ + 1e-6))
    return t_start + np.arange(n_steps + 1, dtype=float) / SAMPLE_RATE_HZ


def resample_10hz(time_s: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linearly interpolate ``values`` given at increasing ``time_s`` onto the 10 Hz grid.

    The grid starts at the first time and ends at the last grid point not after the last time.
    """
    t = grid_10hz(float(time_s[0]), float(time_s[-1]))
    return t, np.interp(t, time_s, values)


def distance_km(time_s: np.ndarray, speed_kmh: np.ndarray) -> float:
    """Distance [km] of a speed trace: trapezoidal integral of km/h over seconds, / 3600."""
    dt = np.diff(time_s)
    return float(np.sum(0.5 * (speed_kmh[1:] + speed_kmh[:-1]) * dt)) / 3600.0
