# Test plans: a TOML specification -> sample-by-sample channel values a test bed plays (CSV).
"""Test plans.

A plan specification (TOML) names the operating profile, the fuel mode and one signal
per excited channel; :func:`build_plan` turns it into a :class:`TestPlan` whose CSV any
test bed can play (one row per 0.1 s, canonical column names).

Example specification (the thesis's first study)::

    [excite]
    duration_s = 300.0
    seed = 1
    fuel = "torque-loop"        # PI on m_inj tracks tq_dem; "direct" plays an m_inj channel
    profile = "eudc"            # n_eng / tq_dem from a cycle (repeated), or "channels"

    [channels.soi]
    signal = "aprbs"            # aprbs | prbs | chirp | alternating | constant
    min = -12.0
    max = 0.0
    min_hold_s = 1.0
    max_hold_s = 5.0

Limits that depend on the operating point (thesis eq. 6.1) name a calibration map::

    [channels.p_boost_sp]
    signal = "alternating"
    period_s = 4.0
    map = "p_cal"               # min = max(floor, cal - below), max = min(ceiling, cal + above)
    below = 50.0
    above = 50.0
    floor = 105.0
    ceiling = 300.0

    [maps.p_cal]
    n_eng = [800.0, 2500.0]
    tq_dem = [0.0, 400.0]
    values = [[110.0, 180.0], [120.0, 260.0]]
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from ..fileio import read_toml, write_text_atomic
from ..signals import SIGNALS
from . import excitation

SHIPPED_PLANS = Path(__file__).resolve().parent / "plans"
"""Test plans shipped with the package (the thesis's studies)."""


def resolve_plan(name_or_path) -> Path:
    """A plan specification by path, or by the name of a shipped plan (e.g. ``fueling_aprbs``)."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = SHIPPED_PLANS / f"{name_or_path}.toml"
    if shipped.is_file():
        return shipped
    names = ", ".join(sorted(q.stem for q in SHIPPED_PLANS.glob("*.toml")))
    raise UserInputError(f"plan file not found; expected a TOML path or a shipped plan ({names})",
                         source=str(name_or_path))


PLAYABLE = ("n_eng", "tq_dem", "m_inj", "soi", "egr_pos", "vgt_pos", "p_boost_sp", "egr_rate_sp")
SIGNAL_KINDS = ("aprbs", "prbs", "chirp", "alternating", "constant")


@dataclass(frozen=True)
class TestPlan:
    """Channel values sample by sample, plus how the fuel is commanded."""

    __test__ = False  # not a pytest test class, despite the name

    time_s: np.ndarray
    """Sample times, 0, dt, 2 dt, ..."""
    channels: dict = field(default_factory=dict)
    """Canonical name -> array (n_eng always; tq_dem in torque-loop mode; m_inj in direct mode)."""
    fuel: str = "torque-loop"
    """``torque-loop`` or ``direct``."""
    airpath: bool = False
    """True when the plan commands p_boost_sp / egr_rate_sp (engine in air-path mode)."""
    seed: int = 0
    """Seed the plan was generated with."""

    @property
    def dt(self) -> float:
        return float(self.time_s[1] - self.time_s[0]) if len(self.time_s) > 1 else 0.1

    def to_csv(self, path) -> Path:
        """Write the plan as CSV (``time_s`` then the channels in canonical order), atomically."""
        names = [c for c in PLAYABLE if c in self.channels]
        buf = io.StringIO()
        buf.write(f"# dyncal test plan: fuel={self.fuel} airpath={int(self.airpath)} seed={self.seed}\n")
        buf.write(",".join(["time_s", *names]) + "\n")
        for i, t in enumerate(self.time_s):
            buf.write(",".join([f"{t:.3f}", *(f"{self.channels[c][i]:.6g}" for c in names)]) + "\n")
        return write_text_atomic(path, buf.getvalue())

    @classmethod
    def read_csv(cls, path) -> "TestPlan":
        """Read a plan CSV, checking columns, finiteness and time."""
        path = Path(path)
        if not path.is_file():
            raise UserInputError("file not found", source=str(path))
        lines = path.read_text().splitlines()
        meta = {}
        if lines and lines[0].startswith("#"):
            for tok in lines[0].lstrip("# ").split()[3:]:
                if "=" in tok:
                    k, v = tok.split("=", 1)
                    meta[k] = v
            lines = lines[1:]
        header = [h.strip() for h in lines[0].split(",")] if lines else []
        if not header or header[0] != "time_s":
            raise UserInputError("expected a header starting with time_s", source=str(path), field="time_s")
        for h in header[1:]:
            if h not in PLAYABLE:
                raise UserInputError(f"not a playable channel; expected one of {', '.join(PLAYABLE)}",
                                     source=str(path), field=h)
        try:
            data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:] if ln.strip()])
        except ValueError as exc:
            raise UserInputError(f"non-numeric value ({exc})", source=str(path)) from None
        if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != len(header):
            raise UserInputError("expected at least two rows with one value per column", source=str(path))
        for j, h in enumerate(header):
            if not np.all(np.isfinite(data[:, j])):
                raise UserInputError("NaN or infinite value", source=str(path), field=h)
        t = data[:, 0]
        if t[0] < 0 or np.any(np.diff(t) <= 0):
            raise UserInputError("time must start at >= 0 and increase", source=str(path), field="time_s")
        channels = {h: data[:, j] for j, h in enumerate(header) if j > 0}
        fuel = meta.get("fuel", "torque-loop" if "tq_dem" in channels else "direct")
        return cls(t, channels, fuel, meta.get("airpath") == "1", int(meta.get("seed", 0)))


# ---- building a plan from a specification --------------------------------------------

def _num(table: dict, key: str, where: str, default=None) -> float:
    v = table.get(key, default)
    if v is None:
        raise UserInputError("missing number", source=where, field=key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise UserInputError(f"expected a finite number, got {v!r}", source=where, field=key)
    return float(v)


def _bilinear(table: dict, name: str, where: str):
    """A callable (n_eng, tq_dem) -> value from a [maps.NAME] table, clipped at the ends."""
    from scipy.interpolate import RegularGridInterpolator

    try:
        x = np.asarray(table["n_eng"], float)
        y = np.asarray(table["tq_dem"], float)
        v = np.asarray(table["values"], float)
    except (KeyError, TypeError, ValueError):
        raise UserInputError("expected n_eng, tq_dem and values arrays", source=where,
                             field=f"maps.{name}") from None
    if v.shape != (len(x), len(y)) or np.any(np.diff(x) <= 0) or np.any(np.diff(y) <= 0):
        raise UserInputError("values must be len(n_eng) x len(tq_dem) with increasing breakpoints",
                             source=where, field=f"maps.{name}")
    f = RegularGridInterpolator((x, y), v)
    return lambda n, t: f(np.column_stack([np.clip(n, x[0], x[-1]), np.clip(t, y[0], y[-1])]))


def _limits(spec: dict, name: str, where: str, maps: dict, n_eng, tq_dem):
    """min and max of a channel, scalars or per sample (eq. 6.1 limit maps)."""
    if "map" in spec:
        m = spec["map"]
        if m not in maps:
            raise UserInputError(f"names map '{m}', which [maps] does not define", source=where,
                                 field=f"channels.{name}.map")
        if n_eng is None or tq_dem is None:
            raise UserInputError("a limit map needs n_eng and tq_dem channels or a cycle profile",
                                 source=where, field=f"channels.{name}.map")
        cal = maps[m](n_eng, tq_dem)
        opt = {k: _num(spec, k, where) if k in spec else None for k in ("floor", "below", "above", "ceiling")}
        lo = cal - opt["below"] if opt["below"] is not None else np.full_like(cal, -np.inf)
        hi = cal + opt["above"] if opt["above"] is not None else np.full_like(cal, np.inf)
        if opt["floor"] is not None:
            lo = np.maximum(opt["floor"], lo)
        if opt["ceiling"] is not None:
            hi = np.minimum(opt["ceiling"], hi)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise UserInputError("a mapped limit needs floor or below, and ceiling or above",
                                 source=where, field=f"channels.{name}")
        return lo, hi
    lo, hi = _num(spec, "min", where), _num(spec, "max", where)
    sig = SIGNALS[name]
    if lo < sig.minimum or hi > sig.maximum or hi <= lo:
        raise UserInputError(f"expected {sig.minimum} <= min < max <= {sig.maximum} {sig.unit}",
                             source=where, field=f"channels.{name}")
    return lo, hi


def build_plan(spec_path, profile_arrays: dict | None = None) -> TestPlan:
    """Build a plan from a specification TOML.

    ``profile_arrays`` supplies ``n_eng`` / ``tq_dem`` of the operating profile when the
    specification's ``profile`` is a cycle (the caller resolves the cycle; the plan stays
    independent of the vehicle model).
    """
    where = str(spec_path)
    doc = read_toml(spec_path)
    for key in doc:
        if key not in ("excite", "channels", "maps"):
            raise UserInputError("unknown table; expected [excite], [channels.*], [maps.*]",
                                 source=where, field=key)
    ex = doc.get("excite", {})
    dt = _num(ex, "dt", where, 0.1)
    n = int(round(_num(ex, "duration_s", where) / dt))
    seed = int(_num(ex, "seed", where, 0))
    fuel = ex.get("fuel", "torque-loop")
    if fuel not in ("torque-loop", "direct"):
        raise UserInputError("expected 'torque-loop' or 'direct'", source=where, field="excite.fuel")
    rng = np.random.default_rng(seed)
    channels: dict[str, np.ndarray] = {}
    if profile_arrays:
        for k, v in profile_arrays.items():
            reps = -(-n // len(v))
            channels[k] = np.tile(np.asarray(v, float), reps)[:n]
    maps = {name: _bilinear(t, name, where) for name, t in doc.get("maps", {}).items()}
    specs = doc.get("channels", {})
    for name in specs:
        if name not in PLAYABLE:
            raise UserInputError(f"not a playable channel; expected one of {', '.join(PLAYABLE)}",
                                 source=where, field=f"channels.{name}")
    # operating channels first: the limit maps of the others are functions of speed and load
    alternating = [c for c, s in specs.items() if s.get("signal") == "alternating"]
    periods = {_num(specs[c], "period_s", where, 4.0) for c in alternating}
    if len(periods) > 1:
        raise UserInputError("alternating channels must share one period_s", source=where)
    r01 = excitation.alternating_holds(n, int(round(periods.pop() / dt)), rng, tuple(alternating)) \
        if alternating else {}
    order = sorted(specs, key=lambda c: (c not in ("n_eng", "tq_dem"), PLAYABLE.index(c)))
    for name in order:
        s = specs[name]
        kind = s.get("signal")
        if kind not in SIGNAL_KINDS:
            raise UserInputError(f"expected one of {', '.join(SIGNAL_KINDS)}", source=where,
                                 field=f"channels.{name}.signal")
        if kind == "constant":
            channels[name] = np.full(n, _num(s, "value", where))
            continue
        lo, hi = _limits(s, name, where, maps, channels.get("n_eng"), channels.get("tq_dem"))
        if kind == "alternating":
            channels[name] = excitation.scale_into_limits(r01[name], lo, hi)
            continue
        if kind == "chirp":
            r = excitation.chirp(n, 0.0, 1.0, _num(s, "f0_hz", where, 0.01), _num(s, "f1_hz", where, 1.0), dt)
        else:
            h0 = max(1, int(round(_num(s, "min_hold_s", where, 1.0) / dt)))
            h1 = max(h0, int(round(_num(s, "max_hold_s", where, 5.0) / dt)))
            gen = excitation.aprbs if kind == "aprbs" else excitation.prbs
            r = gen(n, 0.0, 1.0, h0, h1, rng)
        channels[name] = excitation.scale_into_limits(r, lo, hi)
    if "n_eng" not in channels:
        raise UserInputError("the plan needs an engine speed: a cycle profile or [channels.n_eng]",
                             source=where, field="excite.profile")
    if fuel == "torque-loop" and "tq_dem" not in channels:
        raise UserInputError("fuel = 'torque-loop' needs a torque profile (tq_dem)", source=where,
                             field="excite.fuel")
    if fuel == "direct" and "m_inj" not in channels:
        raise UserInputError("fuel = 'direct' needs [channels.m_inj]", source=where, field="excite.fuel")
    airpath = "p_boost_sp" in channels or "egr_rate_sp" in channels
    return TestPlan(np.round(np.arange(n) * dt, 9), channels, fuel, airpath, seed)
