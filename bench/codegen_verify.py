# Benchmark: generate, compile and verify the demo calibrations; print error, size and tool figures.
"""Print the figures of the code generator on the hand-made demo calibrations.

Run ``python bench/codegen_verify.py [--vectors N] [--cycle eudc|nedc|udc|synthetic] [--out DIR]``. It writes the demo
dynamic set (3 Volterra + 1 Hammerstein-Wiener) and the demo 16 x 16 map set,
the EUDC operating trajectory (or a synthetic one), runs ``generate`` with verification and prints
one table per figure: C vs bit-exact model, fixed vs float error (random
vectors and trajectory), worst-case bounds, Cortex-M4 sizes, cppcheck counts.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from dyncal_gen.codegen.pipeline import CodegenSettings, generate
from dyncal_gen.controllers import examples as ex
from dyncal_gen.controllers import save_element


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vectors", type=int, default=100_000)
    ap.add_argument("--cycle", default="eudc", help="eudc, nedc, udc (dyncal_gen.cycles) or synthetic")
    ap.add_argument("--samples", type=int, default=4000, help="samples of the synthetic trajectory")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    root = Path(args.out or tempfile.mkdtemp(prefix="dyncal_codegen_bench_"))
    for folder, s in (("controllers", ex.demo_dynamic_set()), ("maps", ex.demo_static_set())):
        (root / folder).mkdir(parents=True, exist_ok=True)
        for e in s.elements.values():
            save_element(e, root / folder / f"{e.name}.json")
    if args.cycle == "synthetic":
        t = ex.demo_trajectory(args.samples, seed=11)
        cols = (t["t"], t["n_eng"], t["tq_dem"])
    else:
        from dyncal_gen.cycles.catalogue import operating_trajectory
        tr = operating_trajectory(args.cycle)
        cols = (tr.time_s, tr.n_eng, tr.tq_dem)
    np.savetxt(root / "cycle.csv", np.column_stack(cols), delimiter=",", header="t,n_eng,tq_dem", comments="")
    print(f"trajectory: {args.cycle}, {len(cols[0])} samples")
    t0 = time.perf_counter()
    res = generate(CodegenSettings(out=root / "ecu", controllers=root / "controllers", maps=root / "maps",
                                   verify=True, trajectory=root / "cycle.csv", vectors=args.vectors))
    seconds = time.perf_counter() - t0
    print(f"output: {root / 'ecu'}  ({len(res['files'])} files, {seconds:.1f} s)")
    print(f"bit-exact: {res['bit_exact']}  max LSB diff: {res['max_lsb_diff']}  "
          f"vectors per element: {res['vectors_per_element']}")
    print()
    print(f"{'element':20s} {'output':8s} {'random max err':>15s} {'% range':>8s} "
          f"{'cycle max err':>14s} {'% range':>8s} {'bound':>10s} {'% range':>8s}")
    for name, o in res["outputs"].items():
        tr = res.get("trajectory", {}).get(name, {})
        b = res["worst_case_bounds"][name]
        print(f"{name:20s} {o['output']:8s} {o['max_abs_error']:15.5f} {o['max_error_percent_of_range']:8.4f} "
              f"{tr.get('max_abs_error', float('nan')):14.5f} {tr.get('max_error_percent_of_range', float('nan')):8.4f} "
              f"{b['max_abs_error']:10.5f} {b['max_error_percent_of_range']:8.4f}")
    print()
    for name, w in res["ecu_wrappers"].items():
        print(f"ECU wrapper {name:22s} steps {w['steps']:6d}  bit-exact {w['bit_exact']}  "
              f"state {w['state_bytes']} B")
    arm = res.get("arm_cortex_m4")
    print()
    if arm:
        print(f"{'Cortex-M4 image':16s} {'.text':>7s} {'.rodata':>8s} {'.data':>6s} {'.bss':>5s} {'soft-float':>11s}")
        for name, a in arm.items():
            print(f"{name:16s} {a['text_bytes']:7d} {a['rodata_bytes']:8d} {a['data_bytes']:6d} "
                  f"{a['bss_bytes']:5d} {len(a['soft_float_symbols']):11d}")
    else:
        print("Cortex-M4: arm-none-eabi-gcc not installed, not measured")
    cpp = res.get("cppcheck")
    print()
    if cpp:
        for name, c in cpp.items():
            print(f"cppcheck {name:10s} errors {c['errors']} warnings {c['warnings']} "
                  f"MISRA findings {c['misra_findings']} {c['misra_rules']}")
    else:
        print("cppcheck: not installed, not run")


if __name__ == "__main__":
    main()
