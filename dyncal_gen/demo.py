# `dyncal demo`: the stages that exist, end to end on the default engine (grows with the pipeline).
"""The demo a newcomer runs first.

Today it runs, on passenger-1.5l over the EUDC:

1. engine: build the virtual engine FMU from its C sources;
2. cycle: the EUDC operating trajectory through the default vehicle;
3. drive: the engine over the cycle with the torque-following fuel loop and fixed
   soi / EGR / VGT (the uncalibrated starting point), scored;
4. excite: the thesis's study-1 test plan (APRBS on soi / EGR / VGT, PI fuel loop on the
   EUDC torque), a training run and a separate validation run;
5. identify: NN-NARX models of tq_brk, nox_true and pm, scored in free run on the
   validation run;
6. static: the point-wise production-style 16 x 16 maps, scored in closed loop;
7. codegen: the maps as fixed-point C, compiled and verified bit-exact.

Optimisation, inversion, SIL and the comparison report follow as those stages land.
"""

from __future__ import annotations

import io
import json
import time
from pathlib import Path

import numpy as np

from .fileio import write_bytes_atomic, write_json_atomic
from .scoring import score_run
from .testbed.logs import write_csv

#: Fixed actuator settings of the demo run (a mid-range base calibration).
FIXED_SETTINGS = {"soi": -5.0, "egr_pos": 30.0, "vgt_pos": 50.0}

#: Stages still to come, in pipeline order, printed so the user knows what is missing.
STAGES_TO_FOLLOW = ("optimise", "invert", "sil", "report")

#: Plant models of the fuelling study: NN-NARX as the thesis (5 input delays, 1 output delay,
#: 10 tanh neurons), with the input window starting at lag 0 because the engine's torque and
#: emissions answer the fuel of the same 0.1 s sample.
MODEL_OUTPUTS = ("tq_brk", "nox_true", "pm")
MODEL_INPUTS = ("m_inj", "soi", "egr_pos", "vgt_pos", "n_eng")
MODEL_SETTINGS = dict(input_delays=5, output_delays=1, hidden=(10,), input_delay_start=0, epochs=60)

LOG_COLUMNS = ("time_s", "speed_kmh", "n_eng", "tq_dem", "tq_brk", "m_inj", "soi", "egr_pos", "vgt_pos",
               "p_boost", "egr_rate", "lambda_o", "nox", "nox_true", "pm", "opacity", "mf_fuel")


def drive_cycle(fmu, traj, settings: dict, loop_settings=None) -> dict:
    """Drive ``fmu`` over trajectory ``traj`` with the fuel loop and fixed ``settings``."""
    from .engine import EngineSim
    from .testbed import FuelLoopSettings, TorqueFuelLoop

    loop = TorqueFuelLoop(loop_settings or FuelLoopSettings())
    n = len(traj.time_s)
    log = {k: np.empty(n) for k in LOG_COLUMNS}
    log["time_s"][:], log["speed_kmh"][:] = traj.time_s, traj.speed_kmh
    log["n_eng"][:], log["tq_dem"][:] = traj.n_eng, traj.tq_dem
    first = {"n_eng": float(traj.n_eng[0]), "m_inj": loop.feed_forward(float(traj.tq_dem[0]),
                                                                        float(traj.n_eng[0])), **settings}
    with EngineSim(fmu, start=first) as sim:
        tq_meas = float(traj.tq_dem[0])
        for i in range(n):
            m_inj = loop.step(float(traj.tq_dem[i]), tq_meas, float(traj.n_eng[i]))
            u = {"n_eng": float(traj.n_eng[i]), "m_inj": m_inj, **settings}
            y = sim.step(u)
            tq_meas = y["tq_brk"]
            for k, v in {**u, **y}.items():
                if k in log:
                    log[k][i] = v
    return log


def plot_log(log: dict, title: str) -> bytes:
    """PNG of torque demand vs delivered, fuel, NOx and PM over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    t = log["time_s"]
    axes[0].plot(t, log["tq_dem"], label="tq_dem", lw=1.0)
    axes[0].plot(t, log["tq_brk"], label="tq_brk", lw=1.0)
    axes[0].set_ylabel("torque [Nm]")
    axes[0].legend(loc="upper left")
    axes[1].plot(t, log["m_inj"], lw=1.0, color="C2")
    axes[1].set_ylabel("m_inj [mg]")
    ax_n = axes[1].twinx()
    ax_n.plot(t, log["n_eng"], lw=0.8, color="C7")
    ax_n.set_ylabel("n_eng [rpm]")
    axes[2].plot(t, log["nox_true"], label="nox_true", lw=1.0, color="C3")
    axes[2].plot(t, log["nox"], label="nox (analyser)", lw=0.8, color="C1")
    axes[2].set_ylabel("NOx [ppm]")
    axes[2].legend(loc="upper left")
    axes[3].plot(t, log["pm"], lw=1.0, color="k")
    axes[3].set_ylabel("PM [g/h]")
    axes[3].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def _stage(stages: dict, name: str, progress, number: int, total: int, text: str):
    """Context: announce a stage, time it, and record its summary under ``stages[name]``."""
    import contextlib

    @contextlib.contextmanager
    def run():
        progress(f"[{number}/{total}] {name}: {text}")
        t0 = time.perf_counter()
        record: dict = {}
        yield record
        record["seconds"] = round(time.perf_counter() - t0, 3)
        stages[name] = record

    return run()


def _excite(out: Path, fmu) -> dict:
    """Training (seed 1) and validation (seed 2) runs of the study-1 test plan."""
    from .fileio import read_toml, write_text_atomic
    from .testbed.session import run_session

    from .testbed.plan import SHIPPED_PLANS

    plan = SHIPPED_PLANS / "fueling_aprbs.toml"
    runs = {}
    for label, seed in (("train", 1), ("validation", 2)):
        spec = out / "excite" / f"plan_{label}.toml"
        text = plan.read_text()
        if read_toml(plan)["excite"].get("seed") != seed:
            text = text.replace("seed = 1", f"seed = {seed}", 1)
        write_text_atomic(spec, text)
        runs[label] = run_session(spec, out / "excite" / label, fmu, split=0.95)
    return {"train_samples": runs["train"]["samples"], "validation_samples": runs["validation"]["samples"],
            "nox_delay_s": runs["train"]["delays"].get("nox", {}).get("seconds"),
            "train_log": str(out / "excite" / "train" / "log_aligned.csv"),
            "validation_log": str(out / "excite" / "validation" / "log_aligned.csv")}


def _identify(out: Path, excite: dict) -> dict:
    """NN-NARX plant models, fitted on the training run and scored on the validation run."""
    from .identify.base import evaluate
    from .identify.data import load_csv
    from .identify.nnarx import NnarxModel, NnarxSettings
    from .identify.registry import save_model
    from .identify.threads import limit_threads

    limit_threads(1)
    result = {}
    for name in MODEL_OUTPUTS:
        train = load_csv(excite["train_log"], MODEL_INPUTS, name)
        val = load_csv(excite["validation_log"], MODEL_INPUTS, name)
        model = NnarxModel(NnarxSettings(**MODEL_SETTINGS)).fit([train], [val])
        save_model(model, out / "models" / f"{name}.json")
        sc = evaluate(model, [val])
        result[name] = {"n_params": model.n_params, "r2_percent": round(100 * sc["r2"], 3),
                        "fit_percent": round(sc["fit_percent"], 3), "rmse": sc["rmse"]}
    return result


def _static(out: Path, fmu, engine: str, progress) -> dict:
    """Point-wise production-style maps over speed x torque, scored in closed loop on the EUDC."""
    from .static.output import run_static
    from .static.settings import StaticSettings

    s = run_static(fmu, engine, StaticSettings(), out / "static_pointwise", progress=progress)
    cl = s.get("closed_loop", {})
    keep = ("fuel_economy_nm_per_mg", "nox_mean_ppm", "pm_mean_gph", "torque_rmse_nm")
    return {"grid": s["grid"], "filled_cells": s["filled_cells"],
            "closed_loop": {k: cl[k] for k in keep if k in cl}}


def _codegen(out: Path) -> dict:
    """The static maps as fixed-point C, compiled, verified bit-exact against the integer model."""
    from .codegen.pipeline import CodegenSettings, generate

    res = generate(CodegenSettings(out=out / "ecu", maps=out / "static_pointwise", verify=True,
                                   vectors=100_000, arm=True, cppcheck=False))
    worst = max((o.get("max_error_percent_of_range", 0.0) for o in res.get("outputs", {}).values()),
                default=None)
    return {"files": len(res.get("files", [])), "bit_exact": res.get("bit_exact"),
            "max_lsb_diff": res.get("max_lsb_diff"), "max_error_percent_of_range": worst,
            "arm_cortex_m4": res.get("arm_cortex_m4")}


def run_demo(out_dir, engine: str = "passenger-1.5l", cycle: str = "eudc", progress=print,
             full: bool = True) -> dict:
    """Run the demo into ``out_dir``; returns the summary (also written as summary.json).

    ``full=False`` stops after the fixed-settings drive (the quick first look).
    """
    from .cycles import operating_trajectory
    from .engine.build import build_fmu

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stages: dict = {}
    total = 7 if full else 3
    t0 = time.perf_counter()
    with _stage(stages, "engine", progress, 1, total, f"building {engine} FMU from C sources") as rec:
        fmu = build_fmu(engine, out / "engine.fmu")
        rec["fmu"] = str(fmu)
    with _stage(stages, "cycle", progress, 2, total, f"{cycle} through the default vehicle") as rec:
        traj = operating_trajectory(cycle)
        traj.to_csv(out / f"{cycle}.csv")
        rec["samples"] = len(traj.time_s)
    with _stage(stages, "drive", progress, 3, total, f"{cycle}, fuel loop, fixed soi/egr/vgt {FIXED_SETTINGS}") as rec:
        log = drive_cycle(fmu, traj, FIXED_SETTINGS)
        write_csv(out / f"{cycle}_fixed_settings.csv", log)
        write_bytes_atomic(out / f"{cycle}_fixed_settings.png",
                           plot_log(log, f"{engine} over the {cycle.upper()}, fixed soi/EGR/VGT"))
        rec.update(score_run(log))
    if full:
        with _stage(stages, "excite", progress, 4, total, "study-1 APRBS plan, training and validation runs") as rec:
            rec.update(_excite(out, fmu))
        with _stage(stages, "identify", progress, 5, total, "NN-NARX models of " + ", ".join(MODEL_OUTPUTS)) as rec:
            rec.update(_identify(out, stages["excite"]))
        with _stage(stages, "static", progress, 6, total, "point-wise 16 x 16 maps on the settled engine") as rec:
            rec.update(_static(out, fmu, engine, progress))
        with _stage(stages, "codegen", progress, 7, total, "maps as fixed-point C, compiled and verified") as rec:
            rec.update(_codegen(out))

    summary = {
        "engine": engine, "cycle": cycle, "settings": FIXED_SETTINGS, "stages": stages,
        "n_eng_range_rpm": [float(traj.n_eng.min()), float(traj.n_eng.max())],
        "tq_dem_range_nm": [float(traj.tq_dem.min()), float(traj.tq_dem.max())],
        "stages_to_follow": list(STAGES_TO_FOLLOW),
        "seconds": round(time.perf_counter() - t0, 3),
    }
    summary["files"] = sorted({p.name for p in out.iterdir() if not p.name.startswith(".")} | {"summary.json"})
    write_json_atomic(out / "summary.json", summary)
    return summary
