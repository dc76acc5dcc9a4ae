# `dyncal engine build|info|steady`: build the virtual engine FMU, describe it, settle it at a point.
from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..errors import UserInputError


def register(subparsers) -> None:
    p = subparsers.add_parser("engine", help="virtual engine FMU: build, describe, settle at a point")
    sub = p.add_subparsers(dest="engine_command", metavar="ACTION", parser_class=type(p))
    sub.required = True

    b = sub.add_parser("build", help="build the engine FMU from its C sources")
    _engine_option(b)
    b.add_argument("-o", "--output", required=True, help="FMU file to write (e.g. engine.fmu)")
    b.add_argument("--json", action="store_true", help="print a JSON summary")
    b.set_defaults(func=run_build)

    i = sub.add_parser("info", help="list the FMU's variables")
    _engine_option(i)
    i.add_argument("--fmu", help="describe this FMU file instead of a shipped engine")
    i.add_argument("--json", action="store_true", help="print JSON")
    i.set_defaults(func=run_info)

    s = sub.add_parser("steady", help="settle the engine at an operating point and print all outputs")
    _engine_option(s)
    s.add_argument("--fmu", help="use this FMU (ours or a user's with --port-map)")
    s.add_argument("--port-map", help="port-map TOML for a user FMU")
    s.add_argument("--n-eng", type=float, required=True, help="engine speed [rpm]")
    s.add_argument("--m-inj", type=float, required=True, help="injected fuel [mg/stroke]")
    s.add_argument("--soi", type=float, default=-6.0, help="start of injection [degCA after TDC]")
    s.add_argument("--egr-pos", type=float, default=0.0, help="EGR valve position [%%]")
    s.add_argument("--vgt-pos", type=float, default=60.0, help="VGT position [%%]")
    s.add_argument("--airpath", action="store_true", help="air-path set-point mode (PI loops)")
    s.add_argument("--p-boost-sp", type=float, default=None, help="boost set-point [kPa] (with --airpath)")
    s.add_argument("--egr-rate-sp", type=float, default=None, help="EGR rate set-point [%%] (with --airpath)")
    s.add_argument("--max-time", type=float, default=60.0, help="longest settling time [s]")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.set_defaults(func=run_steady)


def _engine_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--engine", default="passenger-1.5l",
                   help="shipped engine name (passenger-1.5l, v6-3.0l) or an engine TOML path")


def run_build(args) -> int:
    from . import emit_json
    from ..engine.build import build_fmu

    t0 = time.perf_counter()
    path = build_fmu(args.engine, args.output)
    summary = {"fmu": str(path), "engine": args.engine, "bytes": path.stat().st_size,
               "seconds": round(time.perf_counter() - t0, 3)}
    if args.json:
        emit_json(summary)
    else:
        print(f"built {path} ({summary['bytes']} bytes) in {summary['seconds']} s")
    return 0


def run_info(args) -> int:
    from . import emit_json

    if args.fmu:
        import fmpy

        if not Path(args.fmu).is_file():
            raise UserInputError("FMU file not found", source=args.fmu)
        md = fmpy.read_model_description(args.fmu)
        rows = [dict(name=v.name, causality=v.causality, unit=v.unit or "",
                     start=None if v.start is None else float(v.start), description=v.description or "")
                for v in md.modelVariables]
        model = md.modelName
    else:
        from ..engine.build import model_variables
        from ..engine.params import load_engine

        params = load_engine(args.engine)
        rows = [dict(name=v.name, causality=v.causality, unit=v.unit, start=v.start,
                     description=v.description) for v in model_variables(params)]
        model = params.name
    if args.json:
        emit_json({"model": model, "variables": rows})
        return 0
    print(f"{model}: {len(rows)} variables")
    for r in rows:
        start = "" if r["start"] is None else f"{r['start']:g}"
        print(f"  {r['name']:<16} {r['causality']:<10} {r['unit']:<10} {start:>12}  {r['description']}")
    return 0


def run_steady(args) -> int:
    from . import emit_json
    from ..engine.build import cached_fmu
    from ..engine.portmap import PortMap
    from ..engine.runner import settle

    if args.port_map and not args.fmu:
        raise UserInputError("--port-map needs --fmu (the user FMU it describes)", source="--port-map")
    port_map = PortMap.load(args.port_map) if args.port_map else None
    fmu = Path(args.fmu) if args.fmu else cached_fmu(args.engine)
    point = {"n_eng": args.n_eng, "m_inj": args.m_inj, "soi": args.soi, "egr_pos": args.egr_pos,
             "vgt_pos": args.vgt_pos}
    params = dict(port_map.parameters) if port_map else {}
    if args.airpath:
        if args.p_boost_sp is None or args.egr_rate_sp is None:
            raise UserInputError("--airpath needs --p-boost-sp and --egr-rate-sp", source="--airpath")
        point.update(p_boost_sp=args.p_boost_sp, egr_rate_sp=args.egr_rate_sp)
        params["airpath_mode"] = 1.0
    if port_map is not None and port_map.inputs is not None:
        point = {k: v for k, v in point.items() if k in port_map.inputs}
    result = settle(fmu, point, parameters=params, port_map=port_map, max_time=args.max_time)
    result = {"inputs": point, "outputs": {k: v for k, v in result.items() if k not in ("settled", "settle_time_s")},
              "settled": result["settled"], "settle_time_s": result["settle_time_s"], "fmu": str(fmu)}
    if args.json:
        emit_json(result)
        return 0
    print(f"{'settled' if result['settled'] else 'NOT settled'} after {result['settle_time_s']} s")
    from ..signals import signal

    for k, v in result["outputs"].items():
        print(f"  {k:<14} {v:12.4f} {signal(k).unit}")
    return 0
