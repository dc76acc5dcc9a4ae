# The operating trajectory (time, speed, n_eng, tq_dem at 10 Hz) and its CSV file format.
"""Operating trajectory: what a cycle asks of the engine, sample by sample at 10 Hz.

The CSV format is the hand-over to every later stage (testbed, optimisation, SIL): a header
``time_s,speed_kmh,n_eng,tq_dem`` and one row per 0.1 s with fixed decimals, so the same
trajectory always gives the same bytes. ``speed_kmh`` is ``nan`` in every row of a test without
a vehicle (the random torque steps).

Examples
--------
>>> import numpy as np, pathlib, tempfile
>>> t = np.arange(3) / 10.0
>>> traj = Trajectory("demo", t, np.zeros(3), np.full(3, 800.0), np.zeros(3))
>>> p = traj.to_csv(pathlib.Path(tempfile.mkdtemp()) / "demo.csv")
>>> p.read_text().splitlines()[:2]
['time_s,speed_kmh,n_eng,tq_dem', '0.000,0.000,800.00,0.000']
>>> Trajectory.read_csv(p).n_eng.tolist()
[800.0, 800.0, 800.0]
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from ..fileio import write_text_atomic
from ..signals import signal
from .csv_cycle import check_time, read_columns
from .resample import SAMPLE_TIME_S, distance_km

COLUMNS: tuple[str, ...] = ("time_s", "speed_kmh", "n_eng", "tq_dem")
"""Columns of a trajectory CSV, in file order."""

_DECIMALS: dict[str, int] = {"time_s": 3, "speed_kmh": 3, "n_eng": 2, "tq_dem": 3}
_SPACING_TOL_S = 1e-3  # the file keeps 3 decimals of time


def _fmt(values: np.ndarray, decimals: int) -> list[str]:
    # Round first and add 0.0 so that tiny negatives never print as "-0.000".
    rounded = np.round(values, decimals) + 0.0
    return [f"{x:.{decimals}f}" for x in rounded]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Engine operating trajectory at 10 Hz."""

    name: str
    """Cycle name (``eudc``, ``nedc``, ``udc``, ``random-steps``) or the source file's stem."""
    time_s: np.ndarray
    """Time [s], 0.1 s apart."""
    speed_kmh: np.ndarray
    """Vehicle speed [km/h]; NaN throughout when the test has no vehicle (random steps)."""
    n_eng: np.ndarray
    """Engine speed [rpm]."""
    tq_dem: np.ndarray
    """Demanded brake torque [Nm]; negative where the car drives the engine."""

    def __post_init__(self):
        # Frozen, so set through object.__setattr__: every column as a float array of one length.
        for col in COLUMNS:
            object.__setattr__(self, col, np.asarray(getattr(self, col), dtype=float))
        sizes = {getattr(self, col).shape for col in COLUMNS}
        if len(sizes) != 1 or len(sizes.pop()) != 1:
            raise ValueError(f"trajectory {self.name!r}: columns must be 1-D arrays of one length")

    @property
    def samples(self) -> int:
        """Number of samples."""
        return int(self.time_s.size)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def has_vehicle_speed(self) -> bool:
        """False for a test without a vehicle (speed NaN)."""
        return bool(np.isfinite(self.speed_kmh).all())

    def summary(self) -> dict:
        """Headline figures: name, duration, samples, engine speed and torque span, distance."""
        def r(x: float, d: int = 3) -> float:
            return round(float(x), d) + 0.0

        drives = self.has_vehicle_speed
        return {
            "name": self.name,
            "duration_s": r(self.duration_s),
            "samples": self.samples,
            "n_eng_min": r(self.n_eng.min(), 2),
            "n_eng_max": r(self.n_eng.max(), 2),
            "tq_dem_min": r(self.tq_dem.min()),
            "tq_dem_max": r(self.tq_dem.max()),
            "distance_km": r(distance_km(self.time_s, self.speed_kmh), 4) if drives else None,
            "speed_max_kmh": r(self.speed_kmh.max()) if drives else None,
        }

    def to_csv(self, path: str | Path) -> Path:
        """Write the trajectory atomically as ``time_s,speed_kmh,n_eng,tq_dem`` with fixed decimals."""
        cols = [_fmt(getattr(self, c), _DECIMALS[c]) for c in COLUMNS]
        lines = [",".join(COLUMNS)] + [",".join(row) for row in zip(*cols)]
        return write_text_atomic(path, "\n".join(lines) + "\n")

    @classmethod
    def read_csv(cls, path: str | Path, name: str | None = None) -> "Trajectory":
        """Read and check a trajectory CSV (as :meth:`to_csv` writes it; extra columns ignored).

        Refuses, naming file, column and line: a missing column, a non-numeric cell, fewer than
        two rows, a time that is negative, not increasing or not 0.1 s apart, a non-finite or
        out-of-range ``n_eng`` / ``tq_dem``, a negative speed or a speed column that mixes
        numbers and NaN.
        """
        path = Path(path)
        cols, lines = read_columns(path, COLUMNS)
        t = cols["time_s"]
        if t.size < 2:
            raise UserInputError(f"too few rows: expected at least 2 data rows, got {t.size}",
                                 source=str(path), field="time_s")
        check_time(path, t, lines)
        off = np.flatnonzero(np.abs(np.diff(t) - SAMPLE_TIME_S) > _SPACING_TOL_S)
        if off.size:
            k = off[0] + 1
            raise UserInputError(f"line {lines[k]}: expected 10 Hz samples (0.1 s apart), got "
                                 f"{t[k] - t[k - 1]:g} s; give a time_s,speed_kmh cycle CSV "
                                 "instead to have it resampled", source=str(path), field="time_s")
        v = cols["speed_kmh"]
        nan_speed = np.isnan(v)
        if nan_speed.any() and not nan_speed.all():
            k = int(np.flatnonzero(nan_speed)[0])
            raise UserInputError(f"line {lines[k]}: expected a number (nan is allowed only in "
                                 "every row, for a test without a vehicle)", source=str(path),
                                 field="speed_kmh")
        bad = np.flatnonzero(np.isinf(v) | (v < 0))
        if bad.size:
            raise UserInputError(f"line {lines[bad[0]]}: expected a finite speed >= 0 km/h, got "
                                 f"{v[bad[0]]}", source=str(path), field="speed_kmh")
        for col in ("n_eng", "tq_dem"):
            lo, hi = signal(col).range
            x = cols[col]
            bad = np.flatnonzero(~np.isfinite(x) | (x < lo) | (x > hi))
            if bad.size:
                raise UserInputError(f"line {lines[bad[0]]}: expected a finite value in "
                                     f"{lo:g} .. {hi:g} {signal(col).unit}, got {x[bad[0]]}",
                                     source=str(path), field=col)
        return cls(name=name or path.stem, time_s=t, speed_kmh=v, n_eng=cols["n_eng"],
                   tq_dem=cols["tq_dem"])
