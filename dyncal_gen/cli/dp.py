# `dyncal dp`: the thesis's chapter-4 numerical dynamic programming on its grid or a small one.
from __future__ import annotations


def register(subparsers) -> None:
    p = subparsers.add_parser("dp", help="numerical dynamic programming of torque tracking with minimum fuel")
    p.add_argument("--grid", default="small", help="thesis (101 states, 41x11x11x11 controls, 3000 stages) or small")
    p.add_argument("--data", help="training log CSV (default: the fueling APRBS plan run on the engine)")
    p.add_argument("--cycle", default="eudc", help="cycle whose torque is tracked (default eudc)")
    p.add_argument("--verify", action="store_true", help="replay the optimal inputs open-loop on the FMU")
    p.add_argument("--threads", type=int, default=2, help="threads for the backward pass")
    p.add_argument("-o", "--output", help="write the optimal trajectories to this CSV")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from . import emit_json
    from ..optimise.dp_study import run_dp_study
    from ..testbed.logs import write_csv

    out = run_dp_study(args.grid, data=args.data, cycle=args.cycle, verify=args.verify, threads=args.threads)
    if args.output:
        write_csv(args.output, out["trajectories"])
    s = out["summary"]
    if args.json:
        emit_json(s)
    else:
        print(f"DP {s['grid']}: {s['n_states']} states x {s['n_controls']} controls x {s['n_stages']} stages "
              f"in {s['seconds']:.1f} s, cost {s['cost']:.4g}, model torque RMSE {s['model_torque_rmse_nm']:.2f} Nm")
    return 0
