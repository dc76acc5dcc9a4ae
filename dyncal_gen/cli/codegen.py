# `dyncal codegen`: fixed-point C, A2L, DBC and reports from controller and map files.
"""Command ``dyncal codegen``.

    dyncal codegen --controllers DIR --maps DIR -o build/ecu [--verify] [--trajectory CSV] --json
"""

from __future__ import annotations

from ..errors import UserInputError


def register(subparsers) -> None:
    """Add the ``codegen`` subcommand."""
    p = subparsers.add_parser("codegen", help="emit fixed-point C + A2L + DBC from controllers and maps")
    p.add_argument("--controllers", help="folder of controller JSON files (dyncal invert output)")
    p.add_argument("--maps", help="folder of map JSON files (dyncal static output)")
    p.add_argument("-o", "--out", required=True, help="output folder, e.g. build/ecu")
    p.add_argument("--verify", action="store_true",
                   help="compile with gcc and check C == bit-exact model, fixed vs float error")
    p.add_argument("--trajectory", help="CSV with signal-named columns run through the elements too")
    p.add_argument("--vectors", type=int, default=100_000, help="random vectors per element (default 100000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random vectors")
    p.add_argument("--no-arm", action="store_true", help="skip the Cortex-M4 size measurement")
    p.add_argument("--no-cppcheck", action="store_true", help="skip cppcheck")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    """Generate (and optionally verify); exit 0 on success, 1 if verification finds a mismatch."""
    from ..cli import emit_json
    from ..codegen.pipeline import CodegenSettings, generate

    if args.vectors < 1:
        raise UserInputError("expected a positive number of vectors", source="--vectors")
    res = generate(CodegenSettings(out=args.out, controllers=args.controllers, maps=args.maps,
                                   verify=args.verify, trajectory=args.trajectory, vectors=args.vectors,
                                   seed=args.seed, arm=not args.no_arm, cppcheck=not args.no_cppcheck))
    if args.json:
        emit_json(res)
    else:
        print(f"wrote {len(res['files'])} files to {args.out}")
        for name, o in res.get("outputs", {}).items():
            print(f"  {name:24s} {o['output']:8s} max error {o['max_abs_error']:.4g} "
                  f"({o['max_error_percent_of_range']:.3g} % of range), bit-exact {o['bit_exact']}")
    ok = res["source_scan"]["clean"] and res.get("bit_exact", True)
    return 0 if ok else 1
