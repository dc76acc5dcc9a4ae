# `dyncal demo`: run the pipeline stages that exist on the default engine, one command.
from __future__ import annotations

import sys


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="run the calibration pipeline on the default engine")
    p.add_argument("-o", "--output", default="dyncal-demo", help="output folder (default: ./dyncal-demo)")
    p.add_argument("--engine", default="passenger-1.5l", help="engine name or TOML")
    p.add_argument("--cycle", default="eudc", help="drive cycle (eudc, nedc, udc, random-steps or CSV)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from . import emit_json
    from ..demo import STAGES_TO_FOLLOW, run_demo

    progress = (lambda msg: print(msg, file=sys.stderr)) if args.json else print
    summary = run_demo(args.output, engine=args.engine, cycle=args.cycle, progress=progress)
    if args.json:
        emit_json(summary)
        return 0
    d = summary["stages"]["drive"]
    print(f"done in {summary['seconds']:.1f} s -> {args.output}/")
    print(f"  fuel economy {d['fuel_economy_nm_per_mg']:.3f} Nm/mg, mean NOx {d['nox_mean_ppm']:.1f} ppm, "
          f"mean PM {d['pm_mean_gph']:.2f} g/h, torque RMSE {d['torque_rmse_nm']:.2f} Nm")
    print(f"  stages to follow: {', '.join(STAGES_TO_FOLLOW)}")
    return 0
