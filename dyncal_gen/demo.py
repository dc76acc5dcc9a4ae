# `dyncal demo`: the stages that exist, end to end on the default engine (grows with the pipeline).
"""The demo a newcomer runs first.

Today it builds the virtual engine FMU from source, derives the EUDC operating trajectory
through the default vehicle, and drives the engine over it with the torque-following fuel
loop and fixed soi / EGR / VGT settings (the starting point of a calibration), writing the
log as CSV, a plot and a scored summary. Identification, optimisation, inversion, static
maps, code generation and SIL follow as those stages land.
"""

from __future__ import annotations

import io
import json
import time
from pathlib import Path

import numpy as np

from .fileio import write_bytes_atomic, write_json_atomic, write_text_atomic
from .scoring import score_run

#: Fixed actuator settings of the demo run (a mid-range base calibration).
FIXED_SETTINGS = {"soi": -5.0, "egr_pos": 30.0, "vgt_pos": 50.0}

#: Stages still to come, in pipeline order, printed so the user knows what is missing.
STAGES_TO_FOLLOW = ("excite", "identify", "optimise", "invert", "static", "codegen", "sil", "report")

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


def log_to_csv(log: dict) -> str:
    """The log as CSV with fixed formatting (same run, same bytes)."""
    buf = io.StringIO()
    buf.write(",".join(LOG_COLUMNS) + "\n")
    cols = [log[c] for c in LOG_COLUMNS]
    for row in zip(*cols):
        buf.write(",".join(f"{v:.6g}" for v in row) + "\n")
    return buf.getvalue()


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


def run_demo(out_dir, engine: str = "passenger-1.5l", cycle: str = "eudc", progress=print) -> dict:
    """Run the demo into ``out_dir``; returns the summary (also written as summary.json)."""
    from .cycles import operating_trajectory
    from .engine.build import build_fmu

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stages = {}
    t0 = time.perf_counter()
    progress(f"[1/3] engine: building {engine} FMU from C sources")
    fmu = build_fmu(engine, out / "engine.fmu")
    stages["engine"] = {"fmu": str(fmu), "seconds": round(time.perf_counter() - t0, 3)}

    t1 = time.perf_counter()
    progress(f"[2/3] cycle: {cycle} through the default vehicle")
    traj = operating_trajectory(cycle)
    traj.to_csv(out / f"{cycle}.csv")
    stages["cycle"] = {"samples": len(traj.time_s), "seconds": round(time.perf_counter() - t1, 3)}

    t2 = time.perf_counter()
    progress(f"[3/3] drive: {cycle} with the fuel loop and fixed soi/egr/vgt {FIXED_SETTINGS}")
    log = drive_cycle(fmu, traj, FIXED_SETTINGS)
    write_text_atomic(out / f"{cycle}_fixed_settings.csv", log_to_csv(log))
    write_bytes_atomic(out / f"{cycle}_fixed_settings.png",
                       plot_log(log, f"{engine} over the {cycle.upper()}, fixed soi/EGR/VGT"))
    scores = score_run(log)
    stages["drive"] = {**scores, "seconds": round(time.perf_counter() - t2, 3)}

    summary = {
        "engine": engine, "cycle": cycle, "settings": FIXED_SETTINGS, "stages": stages,
        "n_eng_range_rpm": [float(traj.n_eng.min()), float(traj.n_eng.max())],
        "tq_dem_range_nm": [float(traj.tq_dem.min()), float(traj.tq_dem.max())],
        "files": sorted(p.name for p in out.iterdir() if not p.name.startswith(".")),
        "stages_to_follow": list(STAGES_TO_FOLLOW),
        "seconds": round(time.perf_counter() - t0, 3),
    }
    summary["files"] = sorted(set(summary["files"]) | {"summary.json"})
    write_json_atomic(out / "summary.json", summary)
    return summary
