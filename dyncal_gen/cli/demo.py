# `dyncal demo`: run the pipeline stages that exist on the default engine, one command.
from __future__ import annotations

import sys


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="run the calibration pipeline on the default engine")
    p.add_argument("-o", "--output", default="dyncal-demo", help="output folder (default: ./dyncal-demo)")
    p.add_argument("--engine", default="passenger-1.5l", help="engine name or TOML")
    p.add_argument("--cycle", default="eudc", help="drive cycle (eudc, nedc, udc, random-steps or CSV)")
    p.add_argument("--quick", action="store_true", help="stop after the fixed-settings drive (seconds)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from . import emit_json
    from ..demo import STAGES_TO_FOLLOW, run_demo

    progress = (lambda msg: print(msg, file=sys.stderr)) if args.json else print
    summary = run_demo(args.output, engine=args.engine, cycle=args.cycle, progress=progress, full=not args.quick)
    if args.json:
        emit_json(summary)
        return 0
    st = summary["stages"]
    print(f"done in {summary['seconds']:.1f} s -> {args.output}/")
    rows = [("fixed settings + fuel loop", st["drive"])]
    if "static" in st:
        rows.append(("static maps (point-wise)", st["static"]["closed_loop"]))
    print(f"  {'EUDC, closed loop on the engine':<28} {'e [Nm/mg]':>10} {'NOx [ppm]':>10} {'PM [g/h]':>9} "
          f"{'RMSE [Nm]':>10}")
    for label, d in rows:
        print(f"  {label:<28} {d['fuel_economy_nm_per_mg']:10.3f} {d['nox_mean_ppm']:10.1f} "
              f"{d['pm_mean_gph']:9.2f} {d['torque_rmse_nm']:10.2f}")
    if "identify" in st:
        fits = ", ".join(f"{k} {v['r2_percent']:.2f} %" for k, v in st["identify"].items() if k != "seconds")
        print(f"  plant models (NN-NARX, free-run R^2 on the validation run): {fits}")
    if "codegen" in st:
        c = st["codegen"]
        print(f"  ECU C: {c['files']} files, bit-exact {c['bit_exact']}, worst fixed-point error "
              f"{c['max_error_percent_of_range']:.4f} % of range")
    print(f"  stages to follow: {', '.join(STAGES_TO_FOLLOW)}")
    return 0
