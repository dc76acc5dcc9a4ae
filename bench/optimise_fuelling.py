# Benchmark: the fuelling problem on 3000 steps in one NLP, and in the thesis's 15 x 200 segment mode.
"""Prints, for identified NN-NARX models of tq_brk, nox_true and pm (a folder written by
``dyncal identify`` or by ``dyncal demo`` under ``dyncal-demo/models``): the IPOPT status, the
number of variables, the solver seconds, the mean fuel and emissions of the whole-horizon NLP
and of the segment mode, and their ratio (target: the single NLP in at most 60 s).

    python bench/optimise_fuelling.py --models dyncal-demo/models [--limits nox=121.1,pm=2.07]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dyncal_gen.cycles import operating_trajectory
from dyncal_gen.identify.registry import load_model
from dyncal_gen.optimise.problems import FuellingSettings, fuelling, fuelling_segments


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--models", required=True)
    ap.add_argument("--limits", default="nox=121.1,pm=2.07", help="default: the demo's point-wise maps on the EUDC")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--segments", type=int, default=15)
    args = ap.parse_args()
    lim = dict((k, float(v)) for k, v in (p.split("=") for p in args.limits.split(",")))
    models = [load_model(f"{args.models}/{n}.json") for n in ("tq_brk", "nox_true", "pm")]
    traj = operating_trajectory("eudc")
    n = args.steps
    settings = FuellingSettings(nox_limit=lim["nox"], pm_limit=lim["pm"])
    t0 = time.perf_counter()
    full = fuelling(models, traj.n_eng[:n], traj.tq_dem[:n], settings)
    t_full = time.perf_counter() - t0
    t0 = time.perf_counter()
    seg = fuelling_segments(models, traj.n_eng[:n], traj.tq_dem[:n], settings, args.segments)
    t_seg = time.perf_counter() - t0
    print(f"fuelling, {n} steps of the EUDC, limits NOx {lim['nox']} ppm, PM {lim['pm']} g/h")
    print(f"one NLP     : {full.status}, {full.n_variables} variables, {full.iterations} iterations, "
          f"IPOPT {full.seconds:.1f} s (with build {t_full:.1f} s); mean fuel {np.mean(full.inputs['m_inj']):.3f} mg, "
          f"NOx {full.constraints['nox_mean']['value']:.2f} ppm, PM {full.constraints['pm_mean']['value']:.3f} g/h, "
          f"max tracking slack {np.max(full.outputs['tracking_slack']):.3f} Nm")
    nox = np.mean(seg["outputs"]["nox_true"])
    print(f"{args.segments} segments: {'all solved' if seg['success'] else 'NOT all solved'}, "
          f"IPOPT {seg['seconds']:.1f} s (with build {t_seg:.1f} s); mean fuel {np.mean(seg['inputs']['m_inj']):.3f} mg, "
          f"NOx {nox:.2f} ppm, PM {np.mean(seg['outputs']['pm']):.3f} g/h")
    print(f"target (one NLP <= 60 s): {'met' if full.success and t_full <= 60 else 'NOT met'}")


if __name__ == "__main__":
    main()
