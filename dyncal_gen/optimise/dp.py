# Numerical dynamic programming (thesis chapter 4, eq. 4.12-4.17): Bellman recursion on a state grid.
"""Deterministic dynamic programming for one-state models.

The thesis gridded a one-state torque model (eq. 4.16) with 101 states and
41 x 11 x 11 x 11 control candidates over 3000 stages, speed following the cycle,
and needed 21 h 38 min. Here each stage is one vectorised NumPy pass over all
(state, control) pairs; models whose next state is affine in the state with
control-dependent terms (as eq. 4.16 is) are evaluated once per control.

Examples
--------
>>> import numpy as np
>>> model = AffineStateModel(lambda u, n: 0.5 * u[0], a=0.5)      # x+ = 0.5 x + 0.5 u
>>> prob = DPProblem(x_grid=np.linspace(-1, 1, 41), u_grids=[np.linspace(-1, 1, 21)],
...                  target=np.full(20, 0.5), speed=np.zeros(20), P=1.0, Q=np.array([0.0]))
>>> res = solve(model, prob, x0=0.0)
>>> bool(abs(res.x[-1] - 0.5) < 0.05)
True
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..errors import UserInputError


class AffineStateModel:
    """x(k+1) = c(u(k), n(k)) + a * x(k): the structure of eq. 4.16.

    Parameters
    ----------
    c : callable
        ``c(u, n)`` with ``u`` an array of shape (n_inputs, n_controls) and ``n`` the
        stage's (normalised) speed; returns shape (n_controls,).
    a : float
        Coefficient of the state (theta_21).
    """

    def __init__(self, c, a: float):
        self.c = c
        self.a = float(a)

    def next_state(self, x: np.ndarray, u: np.ndarray, n: float) -> np.ndarray:
        """Next states for every (state, control) pair: shape (len(x), n_controls)."""
        return self.c(u, n)[None, :] + self.a * x[:, None]


@dataclass(frozen=True)
class DPProblem:
    """A tracking problem with the stage cost of eq. 4.17 and the terminal cost of section 4.3.3."""

    x_grid: np.ndarray
    """State grid (ascending, evenly spaced; normalised torque)."""
    u_grids: list
    """Control candidates per input (normalised); the control set is their Cartesian product."""
    target: np.ndarray
    """T_d(k), the demanded (normalised) torque per stage; its length is the number of stages N."""
    speed: np.ndarray
    """Normalised engine speed per stage (not gridded: it follows the cycle)."""
    P: float = 1.0
    """Weight of the squared tracking error (T_d - x)^2."""
    Q: np.ndarray = field(default_factory=lambda: np.array([0.0]))
    """Diagonal weights of u Q u^T, with each u measured from its lower bound (so a fuel
    weight penalises fuel, not its distance from the middle of the range)."""
    terminal_target: float | None = None
    """Final target state; None: the last T_d."""
    terminal_tolerance: float | None = None
    """|x(N) - target| within which the terminal cost is 0; None: half a grid cell."""
    terminal_cost: float = 1000.0
    """Terminal cost outside the target set."""

    @property
    def n_controls(self) -> int:
        return int(np.prod([len(g) for g in self.u_grids]))


@dataclass
class DPResult:
    """Outcome of :func:`solve`."""

    x: np.ndarray
    """State trajectory x(0..N) from the forward simulation."""
    u: np.ndarray
    """Optimal controls, shape (N, n_inputs)."""
    cost: float
    """Total cost of the forward-simulated trajectory (stage costs + terminal cost)."""
    value0: float
    """Cost-to-go V_0(x0) interpolated on the grid (what the backward pass promises)."""
    seconds: float
    """Wall time of backward and forward passes."""
    peak_bytes: int
    """Largest working array set of one stage (the memory bound)."""


def control_set(u_grids) -> np.ndarray:
    """All control candidates, shape (n_inputs, n_controls)."""
    mesh = np.meshgrid(*u_grids, indexing="ij")
    return np.stack([m.ravel() for m in mesh])


def _interp_uniform(values: np.ndarray, x0: float, dx: float, x: np.ndarray) -> np.ndarray:
    """Linear interpolation of a cost-to-go on an even grid; +inf outside it (infeasible)."""
    pos = (x - x0) / dx
    n = len(values)
    inside = (pos >= 0.0) & (pos <= n - 1)
    i = np.clip(np.floor(pos).astype(np.int64), 0, n - 2)
    f = pos - i
    out = values[i] * (1.0 - f) + values[i + 1] * f
    return np.where(inside, out, np.inf)


_BIG = np.float32(1e30)   # "infeasible" in float32 (inf would give inf * 0 = nan in the blend)


def _extended(v: np.ndarray):
    """Cost-to-go padded with an infeasible node at each end, and its node-to-node slopes."""
    ext = np.empty(len(v) + 3, dtype=np.float32)
    ext[0] = _BIG
    ext[1:-2] = np.minimum(v, _BIG)
    ext[-2:] = _BIG
    return ext, np.diff(ext)


def _best_cost(pc: np.ndarray, bx: np.ndarray, v_ext: np.ndarray, dv: np.ndarray,
               q: np.ndarray, n_x: int) -> np.ndarray:
    """min over controls of q_j + V(c_j + a x_i) for a chunk of states (float32, clipped)."""
    pos = pc[None, :] + bx[:, None]
    pos += 1.0                                   # index 0 of v_ext is the low infeasible pad
    np.clip(pos, 0.0, n_x + 0.5, out=pos)
    i = pos.astype(np.int32)
    pos -= i
    out = np.take(v_ext, i)
    out += np.take(dv, i) * pos
    out += q[None, :]
    return out.min(axis=1)


def solve(model: AffineStateModel, prob: DPProblem, x0: float, chunk_bytes: int = 64 * 2**20,
          threads: int = 2) -> DPResult:
    """Backward Bellman recursion (eq. 4.12-4.13) then forward simulation of the policy (eq. 4.14).

    The (state x control) work of one stage is processed in chunks of states so the
    working set stays under ``chunk_bytes`` per array whatever the grid size; chunks run
    on ``threads`` threads. Next states off the grid are infeasible (cost +inf).
    """
    t0 = time.perf_counter()
    xg = np.asarray(prob.x_grid, dtype=float)
    dx = xg[1] - xg[0]
    if len(xg) < 2 or not np.allclose(np.diff(xg), dx):
        raise UserInputError("the state grid must be evenly spaced with at least two points")
    U = control_set(prob.u_grids)
    lower = np.array([g[0] for g in prob.u_grids])[:, None]
    Q = np.asarray(prob.Q, dtype=float).reshape(-1, 1)
    if Q.shape[0] != U.shape[0]:
        raise UserInputError(f"Q needs {U.shape[0]} weights, one per input; got {Q.shape[0]}")
    u_cost = np.sum(Q * (U - lower) ** 2, axis=0)                      # (n_controls,)
    N = len(prob.target)
    target_N = prob.target[-1] if prob.terminal_target is None else prob.terminal_target
    tol = 0.5 * dx if prob.terminal_tolerance is None else prob.terminal_tolerance
    V = np.empty((N + 1, len(xg)))
    V[N] = np.where(np.abs(xg - target_N) <= tol + 1e-12, 0.0, prob.terminal_cost)
    n_x = len(xg)
    # chunks bounded by memory, and at least one per thread
    rows = max(1, min(int(chunk_bytes // (4 * U.shape[1])), -(-n_x // max(1, threads))))
    peak = 4 * U.shape[1] * min(rows, n_x) * 4
    scale = np.float32(model.a / dx)
    q32 = u_cost.astype(np.float32)
    with ThreadPoolExecutor(max_workers=threads) as pool:   # NumPy releases the GIL in these loops
        for k in range(N - 1, -1, -1):
            c = model.c(U, prob.speed[k])
            # positions on the grid in float32: the hot loop is memory-bound
            pc = ((c - xg[0]) / dx).astype(np.float32)
            v_ext, dv = _extended(V[k + 1])
            chunks = [(s, min(s + rows, n_x)) for s in range(0, n_x, rows)]
            parts = pool.map(lambda se: _best_cost(pc, xg[se[0]:se[1]].astype(np.float32) * scale,
                                                   v_ext, dv, q32, n_x), chunks)
            best = np.concatenate(list(parts)).astype(float)
            stage_x = prob.P * (prob.target[k] - xg) ** 2
            V[k] = stage_x + np.where(best >= _BIG / 2, np.inf, best)
    # forward pass: at the actual (off-grid) state, minimise over controls again
    x = np.empty(N + 1)
    u = np.empty((N, U.shape[0]))
    x[0] = x0
    cost = 0.0
    for k in range(N):
        c = model.c(U, prob.speed[k])
        nxt = c + model.a * x[k]
        total = _interp_uniform(V[k + 1], xg[0], dx, nxt) + u_cost
        j = int(np.argmin(total))
        if not np.isfinite(total[j]):
            raise UserInputError(f"dynamic programming found no feasible control at stage {k}: "
                                 "every candidate leaves the state grid")
        u[k] = U[:, j]
        cost += prob.P * (prob.target[k] - x[k]) ** 2 + u_cost[j]
        x[k + 1] = nxt[j]
    cost += 0.0 if abs(x[N] - target_N) <= tol + 1e-12 else prob.terminal_cost
    value0 = float(np.interp(x0, xg, V[0]))
    return DPResult(x, u, float(cost), value0, time.perf_counter() - t0, int(peak))


def stage_cost_of(prob: DPProblem, x: np.ndarray, u: np.ndarray) -> float:
    """Total cost (eq. 4.17 + terminal) of any trajectory ``x`` (N+1) under controls ``u`` (N x m)."""
    lower = np.array([g[0] for g in prob.u_grids])
    Q = np.asarray(prob.Q, dtype=float)
    N = len(prob.target)
    track = prob.P * np.sum((prob.target - x[:N]) ** 2)
    effort = float(np.sum(Q * (u - lower) ** 2))
    target_N = prob.target[-1] if prob.terminal_target is None else prob.terminal_target
    tol = 0.5 * (prob.x_grid[1] - prob.x_grid[0]) if prob.terminal_tolerance is None else prob.terminal_tolerance
    return float(track + effort + (0.0 if abs(x[N] - target_N) <= tol + 1e-12 else prob.terminal_cost))
