# `dyncal static`: the conventional speed x torque map calibration (point-wise or cycle-weighted limits).
from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import UserInputError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "static", help="static speed x torque maps by steady-state DoE and optimisation (MBC/CAGE style)")
    p.add_argument("--engine", default="passenger-1.5l", help="shipped engine name or engine TOML")
    p.add_argument("--grid", default="16x16", help="speed x torque points (default 16x16)")
    p.add_argument("--variant", default="pointwise", help="pointwise | cycle-weighted")
    p.add_argument("--cycle", default="eudc", help="cycle for the residence-time weights and the score")
    p.add_argument("--nox-limit", type=float, default=None,
                   help="NOx limit [ppm]: per cell (pointwise, default 230) or cycle mean (default 127)")
    p.add_argument("--pm-limit", type=float, default=None,
                   help="PM limit [g/h]: per cell (pointwise, default none) or cycle mean (default 2.15)")
    p.add_argument("--lambda-min", type=float, default=1.2, help="smoke limit on lambda (default 1.2)")
    p.add_argument("--smoothing", type=float, default=1.0, help="smoothness weight (default 1)")
    p.add_argument("--doe-points", type=int, default=192, help="Sobol points per speed line (default 192)")
    p.add_argument("--speed-range", default=None, help="IDLE:RATED speed axis [rpm] (default: the engine's)")
    p.add_argument("--workers", type=int, default=2, help="engine processes (1 or 2, default 2)")
    p.add_argument("--seed", type=int, default=0, help="DoE seed (default 0)")
    p.add_argument("--no-closed-loop", action="store_true", help="skip the closed-loop score on the cycle")
    p.add_argument("-o", "--output", required=True, help="folder for the 4 map files and the ECU set file")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def _speed_range(text: str | None):
    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise UserInputError(f"expected IDLE:RATED in rpm such as 800:4000, got {text!r}",
                             source="--speed-range") from None
    if not 0 < lo < hi <= 5000:
        raise UserInputError(f"expected 0 < IDLE < RATED <= 5000 rpm, got {text!r}", source="--speed-range")
    return (lo, hi)


def settings_from_args(args):
    """StaticSettings from the parsed options (every bad value -> UserInputError)."""
    from ..static.settings import DoeSettings, StaticSettings, parse_grid

    if not 16 <= args.doe_points <= 4096:
        raise UserInputError(f"expected 16..4096 points per speed line, got {args.doe_points}",
                             source="--doe-points")
    if args.workers not in (1, 2):
        raise UserInputError(f"expected 1 or 2 workers, got {args.workers}", source="--workers")
    return StaticSettings(grid=parse_grid(args.grid), variant=args.variant, cycle=args.cycle,
                          nox_limit_ppm=args.nox_limit, pm_limit_gph=args.pm_limit,
                          lambda_min=args.lambda_min, smoothing=args.smoothing, seed=args.seed,
                          speed_range=_speed_range(args.speed_range),
                          doe=DoeSettings(points_per_speed=args.doe_points, workers=args.workers))


def run(args) -> int:
    from . import emit_json
    from ..cycles import operating_trajectory
    from ..engine.build import cached_fmu
    from ..static.output import run_static

    t0 = time.perf_counter()
    settings = settings_from_args(args)
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise UserInputError("exists and is not a folder", source=str(out))
    operating_trajectory(settings.cycle)  # refuse an unknown cycle before any engine time is spent
    progress = (lambda m: print(m, file=sys.stderr)) if args.json else print
    from ..engine import load_engine

    engine = load_engine(args.engine).name  # a TOML path gets its engine's name (speed envelope)
    fmu = cached_fmu(args.engine)
    summary = run_static(fmu, engine, settings, out, closed_loop=not args.no_closed_loop,
                         progress=progress)
    summary["seconds"] = round(time.perf_counter() - t0, 3)
    if args.json:
        emit_json(summary)
        return 0
    print(f"{summary['variant']} maps {summary['grid'][0]}x{summary['grid'][1]} in {summary['seconds']:.1f} s "
          f"-> {out}/ ({summary['files']['set']})")
    print(f"  filled cells: {summary['filled_cells']['count']}")
    cl = summary.get("closed_loop")
    if cl:
        print(f"  closed loop on the {cl['cycle']}: fuel economy {cl['fuel_economy_nm_per_mg']:.3f} Nm/mg, "
              f"NOx {cl['nox_mean_ppm']:.1f} ppm, PM {cl['pm_mean_gph']:.3f} g/h, torque RMSE "
              f"{cl['torque_rmse_nm']:.2f} Nm ({cl['torque_rmse_percent_of_range']:.2f} % of range)")
    return 0
