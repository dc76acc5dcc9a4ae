# Verification of map settings on the settled engine FMU, with the fuel corrected to meet torque.
"""Run every cell's settings on the engine and correct the fuel until the torque is met.

Torque is close to affine in fuel, so a secant on the settled FMU converges in two or three
holds. One engine per speed line, walking up the torque axis (neighbouring cells are close, so
each hold starts near its steady state); speed lines run in up to two processes.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ..signals import ACTUATORS
from .doe import RESPONSES, hold_point
from .settings import DoeSettings

MAX_SECANT_STEPS = 8


def _verify_line(args) -> tuple[np.ndarray, dict, np.ndarray]:
    from ..engine import EngineSim

    fmu, n_eng, targets, x, slopes, m_max, tol, doe = args
    nt = len(targets)
    xs = np.array(x, dtype=float, copy=True)
    meas = {k: np.full(nt, np.nan) for k in RESPONSES}
    reached = np.zeros(nt, dtype=bool)
    cells = [j for j in range(nt) if np.isfinite(xs[j, 0])]
    if not cells:
        return xs, meas, reached
    first = {"n_eng": n_eng, **dict(zip(ACTUATORS, map(float, xs[cells[0]])))}
    with EngineSim(fmu, start=first) as sim:
        for j in cells:
            m_prev, t_prev = None, None
            m = float(np.clip(xs[j, 0], 0.0, m_max))
            for _ in range(MAX_SECANT_STEPS):
                u = {"n_eng": n_eng, **dict(zip(ACTUATORS, (m, *map(float, xs[j, 1:]))))}
                y, _ = hold_point(sim, u, doe)
                err = targets[j] - y["tq_brk"]
                if abs(err) <= tol:
                    reached[j] = True
                    break
                slope = slopes[j]
                if m_prev is not None and abs(m - m_prev) > 1e-6:
                    s = (y["tq_brk"] - t_prev) / (m - m_prev)
                    slope = s if s > 0.5 * slopes[j] else slopes[j]
                m_new = float(np.clip(m + err / slope, 0.0, m_max))
                if m_new == m:  # saturated at zero fuel or at the fuel limit
                    break
                m_prev, t_prev, m = m, y["tq_brk"], m_new
            xs[j, 0] = m
            for k in RESPONSES:
                meas[k][j] = y[k]
    return xs, meas, reached


def verify_cells(fmu, speeds, torques, x: np.ndarray, slopes: np.ndarray, m_max: float,
                 tol: float, doe: DoeSettings) -> tuple[np.ndarray, dict, np.ndarray]:
    """Measure every finite cell of ``x`` with fuel corrected to meet its torque.

    Parameters
    ----------
    fmu : path
        Engine FMU.
    speeds, torques : arrays
        Grid breakpoints.
    x : array (speeds, torques, 4)
        Settings (NaN rows are skipped).
    slopes : array (speeds, torques)
        Model torque-per-fuel at each cell [Nm/mg], the secant's first slope.
    m_max : float
        Fuel limit [mg/stroke].
    tol : float
        Torque tolerance [Nm].
    doe : DoeSettings
        Hold and settling of each measurement.

    Returns
    -------
    x_corrected, measured, reached
        Settings with the corrected fuel; response -> (speeds, torques) settled values;
        bool (speeds, torques), True where the torque was met within ``tol``.
    """
    jobs = [(str(fmu), float(n), np.asarray(torques, float), x[i], slopes[i], m_max, tol, doe)
            for i, n in enumerate(speeds)]
    if doe.workers <= 1:
        res = [_verify_line(j) for j in jobs]
    else:
        with ProcessPoolExecutor(max_workers=min(2, doe.workers)) as pool:
            res = list(pool.map(_verify_line, jobs))
    xs = np.stack([r[0] for r in res])
    meas = {k: np.stack([r[1][k] for r in res]) for k in RESPONSES}
    reached = np.stack([r[2] for r in res])
    return xs, meas, reached


def _evaluate(sim, n_eng, target, x, slope, m_max, tol, doe):
    """Settings x with the fuel corrected by secant to meet ``target``; returns (x, outputs, met)."""
    x = np.array(x, dtype=float, copy=True)
    y = None
    for _ in range(4):
        u = {"n_eng": n_eng, **dict(zip(ACTUATORS, map(float, x)))}
        y, _ = hold_point(sim, u, doe)
        err = target - y["tq_brk"]
        if abs(err) <= tol:
            return x, y, True
        m_new = float(np.clip(x[0] + err / slope, 0.0, m_max))
        if m_new == x[0]:
            break
        x[0] = m_new
    return x, y, False


def _repair_line(args):
    from ..engine import EngineSim

    fmu, n_eng, jobs, lo, hi, m_max, tol, doe, max_evals = args
    out = []
    if not jobs:
        return out
    first = {"n_eng": n_eng, **dict(zip(ACTUATORS, map(float, jobs[0][2][0])))}
    with EngineSim(fmu, start=first) as sim:
        for j, target, starts, slope, lim in jobs:
            def cost(y, met):
                pen = 0.0
                if lim["nox"] is not None:
                    pen += max(0.0, np.log(max(y["nox_true"], 1e-6) / lim["nox"]))
                if lim["pm"] is not None:
                    pen += max(0.0, np.log(max(y["pm"], 1e-9) / lim["pm"]))
                pen += max(0.0, (lim["lambda"] - y["lambda_o"]) / lim["lambda"])
                return pen, (0.0 if met else 1e3)

            best = None
            for x0 in starts:  # the cell's own setting, its neighbours', a closed-VGT EGR setting
                x, y, met = _evaluate(sim, n_eng, target, x0, slope, m_max, tol, doe)
                pen, miss = cost(y, met)
                f = miss + REPAIR_PENALTY * pen + x[0]
                if best is None or f < best[0] - 1e-6:
                    best = (f, x, y, met, pen)
            step = np.array(REPAIR_STEPS, dtype=float)
            evals = len(starts)
            while evals < max_evals and np.any(step >= REPAIR_MIN_STEPS):
                improved = False
                for k in (1, 2, 3):
                    for sign in (-1.0, 1.0):
                        if step[k - 1] < REPAIR_MIN_STEPS[k - 1] or evals >= max_evals:
                            continue
                        trial = best[1].copy()
                        trial[k] = np.clip(trial[k] + sign * step[k - 1], lo[k], hi[k])
                        if trial[k] == best[1][k]:
                            continue
                        xt, yt, mt = _evaluate(sim, n_eng, target, trial, slope, m_max, tol, doe)
                        evals += 1
                        pt, mi = cost(yt, mt)
                        f = mi + REPAIR_PENALTY * pt + xt[0]
                        if f < best[0] - 1e-6:
                            best, improved = (f, xt, yt, mt, pt), True
                            break
                    if improved:
                        break
                if not improved:
                    step = step / 2.0
            out.append((j, best[1], best[2], best[3], best[4]))
    return out


REPAIR_STEPS = (2.0, 8.0, 10.0)
"""First steps of the on-engine compass search: soi [degCA], EGR [%], VGT [%]."""
REPAIR_MIN_STEPS = (0.5, 1.0, 1.0)
"""The search stops when every step has been halved below these."""
REPAIR_PENALTY = 100.0
"""Fuel-equivalent [mg] of one unit of limit violation (log ratio, or relative lambda)."""


def repair_cells(fmu, speeds, torques, cells, x, slopes, limits, lo, hi, m_max, tol, doe,
                 max_evals: int = 40):
    """On-engine compass search (soi, EGR, VGT; fuel by secant) for cells that miss a limit.

    Parameters
    ----------
    cells : list of (i, j)
        Cells to repair.
    x : array (speeds, torques, 4)
        Current settings of every cell (NaN where none): the cell's own and its four
        neighbours' settings start the search, with a closed-VGT, mid-EGR setting (where EGR
        works) as a last start.
    limits : dict
        (i, j) -> {"nox": ppm or None, "pm": g/h or None, "lambda": lambda_min}.
    lo, hi : arrays
        Actuator bounds (ACTUATORS order).

    Returns
    -------
    dict
        (i, j) -> (settings, outputs, torque met, remaining violation).
    """
    by_line = {}
    ns, nt = x.shape[:2]
    for i, j in cells:
        starts = [x[i, j]]
        for di, dj in ((0, -1), (0, 1), (-1, 0), (1, 0)):
            a, c = i + di, j + dj
            if 0 <= a < ns and 0 <= c < nt and np.all(np.isfinite(x[a, c])) and (a, c) not in cells:
                starts.append(np.array([x[i, j, 0], *x[a, c, 1:]]))
        starts.append(np.array([x[i, j, 0], x[i, j, 1], 0.6 * hi[2], lo[3] + 0.1 * (hi[3] - lo[3])]))
        by_line.setdefault(i, []).append((j, float(torques[j]), starts, float(slopes[i, j]), limits[(i, j)]))
    jobs = [(str(fmu), float(speeds[i]), by_line[i], lo, hi, m_max, tol, doe, max_evals) for i in sorted(by_line)]
    if doe.workers <= 1 or len(jobs) <= 1:
        res = [_repair_line(a) for a in jobs]
    else:
        with ProcessPoolExecutor(max_workers=min(2, doe.workers)) as pool:
            res = list(pool.map(_repair_line, jobs))
    out = {}
    for i, line in zip(sorted(by_line), res):
        for j, xs, y, met, pen in line:
            out[(i, j)] = (xs, y, met, pen)
    return out
