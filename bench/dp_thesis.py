# Benchmark: numerical dynamic programming on the thesis's grid (target: <= 10 min on 2 cores, < 4 GB).
"""Runs ``dyncal dp --grid thesis`` in-process on the fueling APRBS training log, prints the
wall time, the peak resident memory and the ratio to the thesis's 88695 s, and the torque
tracking of the optimal inputs replayed open-loop on the engine FMU. Also times the small
grid in the same process as a baseline.

    python bench/dp_thesis.py [--data train.csv]
"""

from __future__ import annotations

import argparse
import resource
import time

from dyncal_gen.optimise.dp_study import run_dp_study

THESIS_SECONDS = 88695.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--data", help="training log CSV (default: run the fueling plan on the engine)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    small = run_dp_study("small", data=args.data, verify=False)["summary"]
    t_small = time.perf_counter() - t0
    t0 = time.perf_counter()
    out = run_dp_study("thesis", data=args.data, verify=True)["summary"]
    t_thesis = time.perf_counter() - t0
    rss_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print(f"small grid : {small['n_states']} states x {small['n_controls']} controls x {small['n_stages']} "
          f"stages: DP {small['seconds']:.2f} s (with model fit {t_small:.1f} s)")
    print(f"thesis grid: {out['n_states']} states x {out['n_controls']} controls x {out['n_stages']} "
          f"stages: DP {out['seconds']:.1f} s (with fit and replay {t_thesis:.1f} s)")
    print(f"thesis took {THESIS_SECONDS:.0f} s: ratio {THESIS_SECONDS / out['seconds']:.0f}x faster")
    print(f"peak resident memory {rss_gb:.2f} GB (target < 4 GB); stage working set "
          f"{out['peak_working_set_mb']} MB")
    print(f"eq. 4.15 model: {out['n_params']} parameters, training fit {out['model_fit_percent_train']:.2f} %")
    rep = out["engine_replay"]
    print(f"cost {out['cost']:.4f}; model torque RMSE {out['model_torque_rmse_nm']:.2f} Nm; "
          f"replayed on the FMU: torque RMSE {rep['torque_rmse_nm']:.2f} Nm, "
          f"p95 {rep['torque_p95_abs_error_nm']:.2f} Nm, mean fuel {rep['fuel_mean_mg']:.2f} mg")
    print(f"target (<= 600 s): {'met' if out['seconds'] <= 600 else 'NOT met'}")


if __name__ == "__main__":
    main()
