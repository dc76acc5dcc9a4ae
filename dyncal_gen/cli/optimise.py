# `dyncal optimise`: optimal input trajectories over a horizon on identified models (CasADi / IPOPT).
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..errors import UserInputError

PROBLEMS = ("fuelling",)


def register(subparsers) -> None:
    p = subparsers.add_parser("optimise", help="optimal input trajectories on identified models")
    p.add_argument("--models", required=True, help="folder of model JSON files (dyncal identify output)")
    p.add_argument("--trajectory", required=True, help="CSV with time_s,n_eng,tq_dem (dyncal cycle export)")
    p.add_argument("--problem", default="fuelling", help="fuelling (max-torque and airpath to follow)")
    p.add_argument("--limits", required=True, help="emission limits, e.g. nox=126.7,pm=2.15")
    p.add_argument("--tolerance", type=float, default=1.0, help="torque tracking tolerance [Nm]")
    p.add_argument("--steps", type=int, help="optimise only the first N steps of the trajectory")
    p.add_argument("--segments", type=int, help="solve as N sequential segments (the thesis's mode)")
    p.add_argument("-o", "--output", required=True, help="optimal trajectories CSV")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def _limits(text: str) -> dict:
    out = {}
    for part in text.split(","):
        key, _, val = part.partition("=")
        try:
            out[key.strip()] = float(val)
        except ValueError:
            raise UserInputError(f"expected name=number, got '{part}'", source="--limits") from None
    missing = {"nox", "pm"} - set(out)
    if missing:
        raise UserInputError(f"missing limit(s) {', '.join(sorted(missing))}", source="--limits")
    return out


def _load_models(folder: str) -> list:
    from ..identify.registry import load_model

    paths = sorted(Path(folder).glob("*.json"))
    if not paths:
        raise UserInputError("no model JSON files", source=folder)
    return [load_model(p) for p in paths]


def run(args) -> int:
    from . import emit_json
    from ..cycles import Trajectory
    from ..optimise.problems import FuellingSettings, fuelling, fuelling_segments
    from ..testbed.logs import write_csv

    if args.problem not in PROBLEMS:
        raise UserInputError(f"unknown or not yet available problem '{args.problem}'; expected one of "
                             f"{', '.join(PROBLEMS)}", source="--problem")
    limits = _limits(args.limits)
    models = _load_models(args.models)
    traj = Trajectory.read_csv(args.trajectory)
    n = len(traj.tq_dem) if args.steps is None else min(args.steps, len(traj.tq_dem))
    settings = FuellingSettings(nox_limit=limits["nox"], pm_limit=limits["pm"], torque_tolerance=args.tolerance)
    t0 = time.perf_counter()
    if args.segments:
        res = fuelling_segments(models, traj.n_eng[:n], traj.tq_dem[:n], settings, args.segments)
        inputs, outputs = res["inputs"], res["outputs"]
        summary = {"status": "segments", "success": res["success"], "segments": res["segments"],
                   "n_variables": res["n_variables"], "solver_seconds": round(res["seconds"], 3)}
    else:
        sol = fuelling(models, traj.n_eng[:n], traj.tq_dem[:n], settings, source=args.trajectory)
        inputs, outputs = sol.inputs, sol.outputs
        summary = {"status": sol.status, "success": sol.success, "n_variables": sol.n_variables,
                   "n_constraints": sol.n_constraints, "iterations": sol.iterations,
                   "solver_seconds": round(sol.seconds, 3), "objective": sol.objective,
                   "constraints": sol.constraints}
    nox = outputs.get("nox_true", outputs.get("nox"))
    summary.update({"problem": args.problem, "n_steps": n, "seconds": round(time.perf_counter() - t0, 3),
                    "fuel_mean_mg": float(np.mean(inputs["m_inj"])), "nox_mean_ppm": float(np.mean(nox)),
                    "pm_mean_gph": float(np.mean(outputs["pm"])), "limits": limits,
                    "max_tracking_slack_nm": float(np.max(outputs.get("tracking_slack", [0.0])))})
    log = {"time_s": traj.time_s[:n], "n_eng": traj.n_eng[:n], "tq_dem": traj.tq_dem[:n],
           **{k: inputs[k] for k in ("m_inj", "soi", "egr_pos", "vgt_pos")},
           "tq_brk": outputs["tq_brk"], "nox_true": nox, "pm": outputs["pm"]}
    write_csv(args.output, log)
    if args.json:
        emit_json(summary)
    else:
        print(f"{summary['status']}: {n} steps, {summary['n_variables']} variables, {summary['seconds']} s; "
              f"mean fuel {summary['fuel_mean_mg']:.3f} mg, NOx {summary['nox_mean_ppm']:.1f} ppm, "
              f"PM {summary['pm_mean_gph']:.3f} g/h")
    return 0 if summary["success"] else 1
