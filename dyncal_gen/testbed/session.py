# One test-bed session: plan -> FMU run -> MDF4/CSV logs -> analyser delays removed -> train/validation.
"""What ``dyncal excite`` does, as a function other stages (project runner, sweeps) call."""

from __future__ import annotations

import time
from pathlib import Path

from ..errors import UserInputError
from ..fileio import write_json_atomic
from . import logs
from .plan import TestPlan, build_plan
from .player import play

#: Analysers whose transport delay the bed estimates and removes, with the fast signals
#: (measured without delay) that explain them.
DELAYED_ANALYSERS = {"nox": ("m_inj", "n_eng", "egr_rate", "lambda_o", "soi")}


def resolve_profile(spec_path, cycle: str | None, vehicle=None) -> dict | None:
    """n_eng / tq_dem arrays of the plan's operating profile (``excite.profile`` or ``--cycle``)."""
    from ..cycles import operating_trajectory
    from ..fileio import read_toml

    profile = cycle or read_toml(spec_path).get("excite", {}).get("profile", "channels")
    if profile == "channels":
        return None
    traj = operating_trajectory(profile, vehicle=vehicle)
    return {"n_eng": traj.n_eng, "tq_dem": traj.tq_dem}


def run_session(spec_path, out_dir, fmu, parameters: dict | None = None, port_map=None,
                cycle: str | None = None, split: float = 0.7, max_delay_s: float = 8.0) -> dict:
    """Build the plan, play it, log it, align analysers, split; returns the summary."""
    t0 = time.perf_counter()
    out = Path(out_dir)
    plan = build_plan(spec_path, resolve_profile(spec_path, cycle))
    plan.to_csv(out / "plan.csv")
    log = play(fmu, plan, parameters=parameters, port_map=port_map)
    logs.write_mdf4(out / "log.mf4", log)
    logs.write_csv(out / "log.csv", log)

    delays = {}
    aligned = log
    for column, refs in DELAYED_ANALYSERS.items():
        if column not in log or not all(r in log for r in refs):
            continue
        max_lag = int(round(max_delay_s / plan.dt))
        if len(log["time_s"]) < 4 * max_lag:
            raise UserInputError(f"plan too short ({len(log['time_s'])} samples) to estimate the "
                                 f"{column} analyser delay (needs {4 * max_lag})", source=str(spec_path))
        lag = logs.estimate_delay(log[column], {r: log[r] for r in refs}, max_lag, dt=plan.dt)
        delays[column] = {"samples": lag, "seconds": round(lag * plan.dt, 6)}
        aligned = logs.remove_delay(aligned, column, lag)
    logs.write_csv(out / "log_aligned.csv", aligned)
    train, val = logs.split(aligned, split)
    logs.write_csv(out / "train.csv", train)
    logs.write_csv(out / "val.csv", val)
    summary = {
        "plan": str(spec_path), "samples": len(log["time_s"]), "dt": plan.dt, "seed": plan.seed,
        "fuel": plan.fuel, "airpath": plan.airpath, "delays": delays,
        "train_samples": len(train["time_s"]), "validation_samples": len(val["time_s"]),
        "files": {k: str(out / f) for k, f in (("plan", "plan.csv"), ("mdf4", "log.mf4"), ("csv", "log.csv"),
                                               ("aligned", "log_aligned.csv"), ("train", "train.csv"),
                                               ("validation", "val.csv"))},
        "ranges": {k: [float(v.min()), float(v.max())] for k, v in log.items() if k != "time_s"},
        "seconds": round(time.perf_counter() - t0, 3),
    }
    write_json_atomic(out / "excite.json", summary)
    return summary


def replay_plan_csv(plan_csv, fmu, parameters=None, port_map=None) -> dict:
    """Play a plan CSV (from this or another tool) and return the raw log."""
    return play(fmu, TestPlan.read_csv(plan_csv), parameters=parameters, port_map=port_map)
