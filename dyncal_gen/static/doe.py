# Space-filling steady-state test plan per speed line, run point to point on the settled engine FMU.
"""Steady-state DoE on the virtual engine, the way a test bed runs one.

Each speed line gets a scrambled Sobol plan over (m_inj, soi, egr_pos, vgt_pos); the points are
visited in a nearest-neighbour order (short steps settle fast, as an automated test bed orders
its points), each held until the torque stops moving and averaged over the end of the hold.
One :class:`~dyncal_gen.engine.EngineSim` per speed line, so a line's data does not depend on
which process ran it or what ran before (same seed -> same numbers).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from ..signals import ACTUATORS
from .settings import Bounds, DoeSettings

#: Engine outputs kept from every settled point.
RESPONSES: tuple[str, ...] = ("tq_brk", "lambda_o", "nox_true", "pm", "p_boost", "egr_rate")


@dataclass(frozen=True, eq=False)
class LineData:
    """Settled measurements of one speed line."""

    n_eng: float
    """Speed of the line [rpm]."""
    inputs: np.ndarray
    """Actuator settings, shape (points, 4) in :data:`~dyncal_gen.signals.ACTUATORS` order."""
    outputs: dict
    """Response name -> array (points,) of the settled, averaged value."""
    drift: np.ndarray
    """Torque change over the last second of each hold [Nm] (settling check)."""


def sobol_plan(n_points: int, bounds: Bounds, seed: int) -> np.ndarray:
    """Scrambled Sobol points over the actuator bounds, shape (n_points, 4), ACTUATORS order."""
    lo = np.array([bounds.as_dict()[a][0] for a in ACTUATORS])
    hi = np.array([bounds.as_dict()[a][1] for a in ACTUATORS])
    sampler = qmc.Sobol(d=4, scramble=True, seed=np.random.default_rng(seed))
    m = int(np.ceil(np.log2(max(n_points, 2))))
    unit = sampler.random_base2(m)[:n_points]
    return qmc.scale(unit, lo, hi)


def walk_order(points: np.ndarray, span: np.ndarray) -> np.ndarray:
    """Greedy nearest-neighbour visiting order (normalised distance), starting at the lowest fuel."""
    z = points / span
    left = list(range(len(z)))
    cur = int(np.argmin(points[:, 0]))
    order = [cur]
    left.remove(cur)
    while left:
        d = np.abs(z[left] - z[cur]).sum(axis=1)
        cur = left.pop(int(np.argmin(d)))
        order.append(cur)
    return np.array(order)


def hold_point(sim, u: dict, doe: DoeSettings) -> tuple[dict, float]:
    """Hold actuator settings ``u`` on a running engine until settled; mean outputs and drift."""
    dt = sim.dt
    n_avg = max(1, int(round(doe.average_s / dt)))
    per_s = max(1, int(round(1.0 / dt)))
    hist = []
    t = 0.0
    while True:
        hist.append(sim.step(u))
        t += dt
        if t + 1e-9 >= doe.hold_s and len(hist) > per_s:
            drift = hist[-1]["tq_brk"] - hist[-1 - per_s]["tq_brk"]
            if abs(drift) < doe.settle_tolerance_nm or t + 1e-9 >= doe.max_hold_s:
                break
    tail = hist[-n_avg:]
    return {k: float(np.mean([y[k] for y in tail])) for k in RESPONSES}, float(drift)


def measure_line(fmu, n_eng: float, points: np.ndarray, doe: DoeSettings) -> LineData:
    """Run ``points`` (rows of m_inj, soi, egr_pos, vgt_pos) at speed ``n_eng`` on a fresh engine."""
    from ..engine import EngineSim

    out = {k: np.empty(len(points)) for k in RESPONSES}
    drift = np.empty(len(points))
    first = {"n_eng": float(n_eng), **dict(zip(ACTUATORS, map(float, points[0])))}
    with EngineSim(fmu, start=first) as sim:
        for i, row in enumerate(points):
            u = {"n_eng": float(n_eng), **dict(zip(ACTUATORS, map(float, row)))}
            y, drift[i] = hold_point(sim, u, doe)
            for k in RESPONSES:
                out[k][i] = y[k]
    return LineData(float(n_eng), np.array(points, dtype=float), out, drift)


def _line_job(args) -> LineData:
    fmu, n_eng, points, doe = args
    return measure_line(fmu, n_eng, points, doe)


def run_doe(fmu, speeds, bounds: Bounds, doe: DoeSettings, seed: int,
            extra: dict | None = None) -> list[LineData]:
    """Run the Sobol plan on every speed line (in up to ``doe.workers`` processes).

    Parameters
    ----------
    fmu : path
        Engine FMU.
    speeds : sequence of float
        Speed lines [rpm] (the map's speed breakpoints).
    bounds, doe : Bounds, DoeSettings
        Region and settling of the plan.
    seed : int
        Sobol scrambling seed; line ``i`` uses ``seed * 1000 + i``.
    extra : dict, optional
        Speed index -> extra points (rows in ACTUATORS order) appended to that line's plan
        (fixed corners such as zero fuel, which every calibration needs measured).
    """
    span = np.array([bounds.as_dict()[a][1] - bounds.as_dict()[a][0] for a in ACTUATORS])
    jobs = []
    for i, n in enumerate(speeds):
        pts = sobol_plan(doe.points_per_speed, bounds, seed * 1000 + i)
        if extra and i in extra:
            pts = np.vstack([pts, np.asarray(extra[i], dtype=float)])
        jobs.append((str(fmu), float(n), pts[walk_order(pts, span)], doe))
    if doe.workers <= 1 or len(jobs) == 1:
        return [_line_job(j) for j in jobs]
    with ProcessPoolExecutor(max_workers=min(2, doe.workers)) as pool:
        return list(pool.map(_line_job, jobs))
