# Benchmark: `dyncal static` 16 x 16, both variants: seconds, verified limits and the closed-loop EUDC table.
"""Runs the static calibration of the default engine for both variants (the same seeded DoE) and
prints the seconds each took, the cells that needed filling, the limits as verified on the
settled engine, and the closed-loop float score of each variant's maps on the EUDC (fuel
economy e = mean tq_brk / mean m_inj, mean NOx, mean PM, torque RMSE against the must-show bound
of 3 % of the cycle's torque range). The thesis's production maps gave 4.17 Nm/mg, 126.73 ppm
and 2.15 g/h on its engine's EUDC.

    python bench/static_calibration.py [--grid 16x16] [--engine passenger-1.5l] [-o DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from dyncal_gen.engine.build import cached_fmu
from dyncal_gen.static import StaticSettings, parse_grid, run_static


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--engine", default="passenger-1.5l")
    ap.add_argument("--grid", default="16x16")
    ap.add_argument("--cycle", default="eudc")
    ap.add_argument("-o", "--output", default=None, help="keep the maps here (default: a temporary folder)")
    ap.add_argument("--with-smoke-only", action="store_true",
                    help="also calibrate with the smoke limit only (NOx limit 4000 ppm): the fuel the limits cost")
    args = ap.parse_args()
    fmu = cached_fmu(args.engine)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(args.output or tmp)
        runs = [("pointwise", None), ("cycle-weighted", None)]
        if args.with_smoke_only:
            runs.append(("smoke-only", 4000.0))
        for label, nox in runs:
            variant = "pointwise" if label == "smoke-only" else label
            t0 = time.perf_counter()
            s = run_static(fmu, args.engine, StaticSettings(grid=parse_grid(args.grid), variant=variant,
                                                              cycle=args.cycle, nox_limit_ppm=nox),
                           base / label, progress=lambda m: print("  " + m))
            secs = time.perf_counter() - t0
            rows.append((label, secs, s))
            print(f"{label}: {secs:.1f} s ({s['calibration_seconds']:.1f} s calibration), "
                  f"{s['filled_cells']['count']} filled cells, limits on the engine:")
            fit = s["model_fit"]
            print("    model fit (5-fold CV R^2 %, worst / mean speed line): " + ", ".join(
                f"{k} {v['r2_percent_min']:.1f} / {v['r2_percent_mean']:.1f}" for k, v in fit.items()))
            for name, c in s["verification"]["limits"].items():
                print(f"    {name:28s} value {c['value']:9.3f}  limit {c['limit']:8.3f}  "
                      f"{'met' if c['met'] else 'NOT met'}")
    print()
    print(f"closed loop, float, on the FMU over the {args.cycle.upper()} (pure feedforward maps)")
    print(f"{'variant':16s} {'seconds':>8s} {'e [Nm/mg]':>10s} {'NOx [ppm]':>10s} {'PM [g/h]':>9s} "
          f"{'RMSE [Nm]':>10s} {'% range':>8s}  must-show (< 3 %)")
    for variant, secs, s in rows:
        c = s["closed_loop"]
        print(f"{variant:16s} {secs:8.1f} {c['fuel_economy_nm_per_mg']:10.4f} {c['nox_mean_ppm']:10.2f} "
              f"{c['pm_mean_gph']:9.3f} {c['torque_rmse_nm']:10.3f} {c['torque_rmse_percent_of_range']:8.2f}  "
              f"{'met' if c['torque_rmse_percent_of_range'] < 3.0 else 'NOT met'}")
    print(f"{'thesis maps':16s} {'':8s} {4.17:10.4f} {126.73:10.2f} {2.15:9.3f}")


if __name__ == "__main__":
    main()
