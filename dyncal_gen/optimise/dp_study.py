# The thesis's chapter-4 study end to end: eq. 4.15 torque model -> DP over the EUDC -> replay on the FMU.
"""``dyncal dp``: fit the one-state torque model on a test-bed log, solve the tracking /
fuel problem by dynamic programming on the thesis's grid (or a small one), and optionally
replay the optimal inputs open-loop on the engine FMU."""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from .dp import DPProblem, solve
from .torque_poly import INPUTS, TorqueModel


@dataclass(frozen=True)
class DPGrid:
    """State and control discretisation."""

    n_states: int
    """Points of the (normalised torque) state grid."""
    n_fuel: int
    """Candidates for m_inj."""
    n_other: int
    """Candidates for each of vgt_pos, egr_pos, soi."""
    n_stages: int
    """Stages (0.1 s each)."""


GRIDS = {
    "thesis": DPGrid(101, 41, 11, 3000),   # section 4.3.3
    "small": DPGrid(41, 21, 3, 300),
}

#: Stage-cost weights: P on the normalised tracking error, Q on (fuel, vgt, egr, soi) measured
#: from their lower bounds. Fuel dominates Q; the small weights on the others only break ties
#: between equally good settings so the trajectories do not chatter.
DEFAULT_P = 1.0
DEFAULT_Q = (1e-3, 1e-5, 1e-5, 1e-5)


def _read_log(path) -> dict:
    from ..identify.data import read_csv_columns

    log = read_csv_columns(path)
    for name, col in log.items():
        if not np.all(np.isfinite(col)):
            raise UserInputError("NaN or empty cells", source=str(path), field=name)
    return log


def default_training_log(engine: str = "passenger-1.5l") -> dict:
    """Train split of the shipped fueling APRBS plan run on the engine (deterministic)."""
    from ..engine.build import cached_fmu
    from ..testbed.session import run_session

    from ..testbed.plan import SHIPPED_PLANS

    plan = SHIPPED_PLANS / "fueling_aprbs.toml"
    with tempfile.TemporaryDirectory() as tmp:
        run_session(plan, tmp, cached_fmu(engine))
        return _read_log(Path(tmp) / "train.csv")


def build_problem(model: TorqueModel, grid: DPGrid, cycle: str = "eudc",
                  P: float = DEFAULT_P, Q=DEFAULT_Q):
    """DP problem tracking the cycle's torque with the cycle's speed; returns (problem, x0, trajectory)."""
    from ..cycles import operating_trajectory

    traj = operating_trajectory(cycle)
    if len(traj.tq_dem) < grid.n_stages + 1:
        raise UserInputError(f"cycle '{cycle}' has {len(traj.tq_dem)} samples, fewer than the "
                             f"{grid.n_stages + 1} the grid's stages need")
    r = model.ranges
    tq = model.normalise(np.clip(traj.tq_dem, *r["tq_brk"]), r["tq_brk"])
    n = model.normalise(np.clip(traj.n_eng, *r["n_eng"]), r["n_eng"])
    N = grid.n_stages
    # x(k) is the torque answering u(k-1): stage k tracks T_d(k) with x(k); u(k) acts at speed n(k+1)
    u_grids = [np.linspace(-1, 1, grid.n_fuel)] + [np.linspace(-1, 1, grid.n_other)] * 3
    prob = DPProblem(x_grid=np.linspace(-1, 1, grid.n_states), u_grids=u_grids, target=tq[:N],
                     speed=n[1:N + 1], P=P, Q=np.asarray(Q, float), terminal_target=float(tq[N]),
                     terminal_tolerance=2.0 / (grid.n_states - 1))
    return prob, float(tq[0]), traj


def replay_on_engine(model: TorqueModel, u_norm: np.ndarray, traj, engine="passenger-1.5l") -> dict:
    """Play the optimal inputs open-loop on the FMU; torque RMSE against demand and model."""
    from ..engine.build import cached_fmu
    from ..engine.runner import simulate

    r = model.ranges
    N = len(u_norm)
    phys = {c: model.denormalise(u_norm[:, i], r[c]) for i, c in enumerate(INPUTS[:4])}
    phys["n_eng"] = traj.n_eng[1:N + 1]
    res = simulate(cached_fmu(engine), phys)
    dem = traj.tq_dem[1:N + 1]
    err = res["tq_brk"] - dem
    return {"torque_rmse_nm": float(np.sqrt(np.mean(err ** 2))),
            "torque_p95_abs_error_nm": float(np.percentile(np.abs(err), 95)),
            "fuel_mean_mg": float(np.mean(phys["m_inj"])), "tq_brk": res["tq_brk"]}


def run_dp_study(grid_name: str = "small", data=None, cycle: str = "eudc", verify: bool = False,
                 threads: int = 2) -> dict:
    """Fit, solve and (optionally) verify; returns the JSON summary and the trajectories."""
    if grid_name not in GRIDS:
        raise UserInputError(f"unknown grid '{grid_name}'; expected one of {', '.join(GRIDS)}", source="--grid")
    grid = GRIDS[grid_name]
    log = _read_log(data) if data else default_training_log()
    model = TorqueModel.fit_log(log)
    prob, x0, traj = build_problem(model, grid, cycle)
    res = solve(model.state_model(), prob, x0, threads=threads)
    r = model.ranges
    summary = {
        "grid": grid_name, "seconds": round(res.seconds, 3), "n_states": grid.n_states,
        "n_controls": prob.n_controls, "n_stages": grid.n_stages, "cost": res.cost,
        "value_x0": res.value0, "peak_working_set_mb": round(res.peak_bytes / 2**20, 1),
        "model_fit_percent_train": round(model.best_fit(log), 3), "n_params": int(model.theta.size),
        "model_torque_rmse_nm": float(np.sqrt(np.mean((model.denormalise(res.x[1:], r["tq_brk"])
                                                       - traj.tq_dem[1:grid.n_stages + 1]) ** 2))),
    }
    trajectories = {"time_s": traj.time_s[1:grid.n_stages + 1], "tq_dem": traj.tq_dem[1:grid.n_stages + 1],
                    "tq_model": model.denormalise(res.x[1:], r["tq_brk"]),
                    "n_eng": traj.n_eng[1:grid.n_stages + 1]}
    for i, c in enumerate(INPUTS[:4]):
        trajectories[c] = model.denormalise(res.u[:, i], r[c])
    if verify:
        rep = replay_on_engine(model, res.u, traj)
        trajectories["tq_brk"] = rep.pop("tq_brk")
        summary["engine_replay"] = rep
    return {"summary": summary, "trajectories": trajectories}
