# Which cycle a name or path means, and the one call that turns it into an operating trajectory.
"""Cycle selection: a shipped cycle name or a CSV path -> speed trace -> operating trajectory.

Examples
--------
>>> traj = operating_trajectory("eudc")
>>> traj.samples, round(traj.duration_s)
(4001, 400)
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from .csv_cycle import read_speed_csv
from .modal import modal_cycle
from .random_steps import random_steps
from .trajectory import Trajectory
from .vehicle import Vehicle, engine_demand, load_vehicle

RANDOM_STEPS: str = "random-steps"
"""Name of the random torque-step test (no vehicle: n_eng and tq_dem directly)."""

CYCLE_NAMES: tuple[str, ...] = ("eudc", "nedc", "udc", RANDOM_STEPS)
"""Cycles shipped with dyncal; anything else must be a path to a ``time_s,speed_kmh`` CSV."""

_EXPECTED = f"one of {', '.join(CYCLE_NAMES)} or a path to a CSV with columns time_s,speed_kmh"


def _resolve(name_or_csv_path: str | os.PathLike) -> tuple[str, Path | None]:
    """``(cycle name, None)`` for a shipped cycle, ``(file stem, path)`` for a CSV file."""
    text = str(name_or_csv_path)
    if text.lower() in CYCLE_NAMES and not isinstance(name_or_csv_path, Path):
        return text.lower(), None
    path = Path(text)
    if path.is_file():
        return path.stem, path
    if path.suffix.lower() == ".csv" or os.sep in text:
        raise UserInputError(f"file not found; expected {_EXPECTED}", source=text)
    raise UserInputError(f"unknown cycle '{text}'; expected {_EXPECTED}", source="cycle")


def speed_trace(name_or_csv_path: str | os.PathLike, seed: int = 0
                ) -> tuple[np.ndarray, np.ndarray]:
    """Time [s] and vehicle speed [km/h] of a cycle at 10 Hz.

    ``random-steps`` has no vehicle: its speed is NaN throughout (its time axis is the test's).
    ``seed`` only matters for ``random-steps``.
    """
    name, path = _resolve(name_or_csv_path)
    if path is not None:
        return read_speed_csv(path)
    if name == RANDOM_STEPS:
        t, _, _ = random_steps(seed)
        return t, np.full(t.size, np.nan)
    cyc = modal_cycle(name)
    return cyc.time_s, cyc.speed_kmh


def operating_trajectory(name_or_csv_path: str | os.PathLike, vehicle: Vehicle | None = None,
                         seed: int = 0) -> Trajectory:
    """Engine speed and torque demand at 10 Hz for a cycle driven by ``vehicle``.

    Parameters
    ----------
    name_or_csv_path : str or path
        One of :data:`CYCLE_NAMES`, or a CSV file with ``time_s`` and ``speed_kmh``.
    vehicle : Vehicle, optional
        Defaults to the shipped C-segment car. Not used by ``random-steps``.
    seed : int
        Seed of ``random-steps`` (ignored by the other cycles).
    """
    name, path = _resolve(name_or_csv_path)
    if name == RANDOM_STEPS and path is None:
        t, n, tq = random_steps(seed)
        return Trajectory(name=name, time_s=t, speed_kmh=np.full(t.size, np.nan), n_eng=n,
                          tq_dem=tq)
    car = vehicle if vehicle is not None else load_vehicle(None)
    if path is not None:
        t, v = read_speed_csv(path)
        declutched = None
        source = str(path)
    else:
        cyc = modal_cycle(name)
        t, v, declutched, source = cyc.time_s, cyc.speed_kmh, cyc.declutched, name
    demand = engine_demand(t, v, car, declutched=declutched, source=source)
    return Trajectory(name=name, time_s=t, speed_kmh=v, n_eng=demand.n_eng, tq_dem=demand.tq_dem)
