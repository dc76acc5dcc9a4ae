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
