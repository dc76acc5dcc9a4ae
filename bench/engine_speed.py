# Benchmark: wall time of 1000 s of engine time at 0.1 s steps through fmpy (target: under 2 s).
"""Prints the real-time factor of the virtual engine FMU on one core, for the FMU alone
(doStep) and with the Python input/output exchange a test bed does every step, and the
ratio of the two.

    python bench/engine_speed.py [--engine passenger-1.5l] [--seconds 1000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from dyncal_gen.engine import EngineSim, simulate
from dyncal_gen.engine.build import build_fmu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--engine", default="passenger-1.5l")
    ap.add_argument("--seconds", type=float, default=1000.0)
    args = ap.parse_args()
    n = int(round(args.seconds / 0.1))
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_fmu(args.engine, Path(tmp) / "engine.fmu")
        rng = np.random.default_rng(0)
        hold = lambda lo, hi: np.repeat(rng.uniform(lo, hi, n // 20 + 1), 20)[:n]  # noqa: E731
        inputs = dict(n_eng=hold(900, 3500), m_inj=hold(2, 40), soi=hold(-12, 0),
                      egr_pos=hold(0, 80), vgt_pos=hold(30, 100))

        with EngineSim(fmu, start={k: v[0] for k, v in inputs.items()}) as sim:
            t0 = time.perf_counter()
            for _ in range(n):
                sim.advance()
            t_step = time.perf_counter() - t0

        t0 = time.perf_counter()
        res = simulate(fmu, inputs)
        t_full = time.perf_counter() - t0
        assert np.all(np.isfinite(res["tq_brk"]))

    print(f"engine: {args.engine}, {args.seconds:.0f} s of engine time, {n} steps of 0.1 s, "
          f"RK4 substeps of 5 ms")
    print(f"doStep only:           {t_step:7.3f} s wall   real-time factor {args.seconds / t_step:8.0f}")
    print(f"with inputs + outputs: {t_full:7.3f} s wall   real-time factor {args.seconds / t_full:8.0f}")
    print(f"ratio full / doStep:   {t_full / t_step:7.2f}")
    print(f"target (< 2 s wall for 1000 s): {'met' if t_full * 1000.0 / args.seconds < 2.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
