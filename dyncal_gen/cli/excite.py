# `dyncal excite`: a test plan (APRBS, PRBS, chirp, alternating holds) played on the engine -> logs.
from __future__ import annotations

from pathlib import Path

from ..errors import UserInputError


def register(subparsers) -> None:
    p = subparsers.add_parser("excite", help="design and run a transient identification test")
    p.add_argument("plan", help="test plan specification (TOML path, or a shipped plan: fueling_aprbs)")
    p.add_argument("--engine", default="passenger-1.5l", help="engine name or TOML (built and cached)")
    p.add_argument("--fmu", help="run this FMU instead (ours, or a user's with --port-map)")
    p.add_argument("--port-map", help="port-map TOML for a user FMU")
    p.add_argument("--cycle", help="operating profile (eudc, nedc, udc, random-steps, CSV); overrides the plan's")
    p.add_argument("--split", type=float, default=0.7, help="training fraction of the record (default 0.7)")
    p.add_argument("--noise", action="store_true", help="seeded measurement noise on the engine outputs")
    p.add_argument("--noise-seed", type=int, default=1, help="seed of the measurement noise")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from . import emit_json
    from ..engine.build import cached_fmu
    from ..engine.portmap import PortMap
    from ..testbed.session import run_session

    from ..testbed.plan import resolve_plan

    plan = resolve_plan(args.plan)
    port_map = PortMap.load(args.port_map) if args.port_map else None
    fmu = Path(args.fmu) if args.fmu else cached_fmu(args.engine)
    params = dict(port_map.parameters) if port_map else {}
    if args.noise:
        params.update(noise_on=1.0, noise_seed=float(args.noise_seed))
    summary = run_session(plan, args.output, fmu, parameters=params, port_map=port_map,
                          cycle=args.cycle, split=args.split)
    if args.json:
        emit_json(summary)
    else:
        d = ", ".join(f"{k} {v['seconds']} s" for k, v in summary["delays"].items()) or "none"
        print(f"{summary['samples']} samples -> {args.output}/ (analyser delays removed: {d}) "
              f"in {summary['seconds']} s")
    return 0
