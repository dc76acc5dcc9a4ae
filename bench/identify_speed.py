# Training seconds and validation fit of every identification structure on 3000 synthetic samples.
"""Benchmark: default fit of each structure on a 3000-sample record.

Run ``python bench/identify_speed.py [--threads 1]``. Prints, per output of a
five-input engine-like synthetic plant and per structure, the training
seconds, the parameter count and the free-run fit / R^2 on a separate
1500-sample validation record; then the Hammerstein-Wiener pole recovery on
the synthetic Hammerstein-Wiener system. The issue asks for a default fit of
any structure under 60 s on 2 cores.

Measured 2026-12-13 on the shared 2-core machine (load ~4): slowest default fit 43 s
(SSNN, 105 weights); NN-NARX 18-28 s, HW 7-10 s, polynomial/Volterra under 0.3 s;
HW on the synthetic system: fit 98.87 %, largest pole error 0.19 %.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dyncal_gen.identify import evaluate, make_model
from dyncal_gen.identify.synthetic import HW_TRUE_POLES, engine_like, hammerstein_wiener_system
from dyncal_gen.identify.threads import limit_threads

STRUCTURES = ("volterra", "polynomial", "narx", "ssnn", "hw")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1, help="BLAS and torch threads (default 1)")
    ap.add_argument("--outputs", default="torque,nox,pm")
    ap.add_argument("--structures", default=",".join(STRUCTURES))
    args = ap.parse_args()
    import torch  # noqa: F401  (loaded so limit_threads covers it)

    limit_threads(args.threads)
    train, val = engine_like(3000, seed=1), engine_like(1500, seed=2)
    print(f"{'output':<8} {'structure':<11} {'params':>6} {'train s':>8} {'fit %':>7} {'R2 %':>7}")
    worst = 0.0
    for out in args.outputs.split(","):
        for kind in args.structures.split(","):
            m = make_model(kind, {"seed": 0} if kind in ("narx", "ssnn", "hw") else {})
            t0 = time.perf_counter()
            m.fit(train[out])
            dt = time.perf_counter() - t0
            worst = max(worst, dt)
            s = evaluate(m, val[out], skip=5)
            print(f"{out:<8} {kind:<11} {m.n_params:>6} {dt:>8.1f} {s['fit_percent']:>7.2f} {100 * s['r2']:>7.2f}",
                  flush=True)
    print(f"slowest default fit: {worst:.1f} s (limit 60 s)")
    tr, va = hammerstein_wiener_system(3000, seed=1), hammerstein_wiener_system(1500, seed=2)
    m = make_model("hw")
    t0 = time.perf_counter()
    m.fit(tr, validation=va)
    dt = time.perf_counter() - t0
    errs = [max(min(abs(e - p) for e in est) / abs(p) for p in true) for est, true in zip(m.poles(), HW_TRUE_POLES)]
    print(f"HW on the synthetic Hammerstein-Wiener system: fit {evaluate(m, va)['fit_percent']:.2f} %, "
          f"largest pole error {100 * max(errs):.2f} %, {dt:.1f} s")
    for est, true in zip(m.poles(), HW_TRUE_POLES):
        print("  poles", np.round(est, 4), "true", np.round(np.array(true), 4))


if __name__ == "__main__":
    main()
