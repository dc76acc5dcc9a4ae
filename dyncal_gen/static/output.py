# Writing a static calibration: the 4 map files, the ECU set file, the report; closed-loop score.
"""Files of ``dyncal static`` (all written atomically, only after everything has been computed).

``DIR/<actuator>_map_<variant>.json`` (four LookupMaps), ``DIR/static_<variant>.json`` (the ECU
set naming them) and ``DIR/static_<variant>_report.json`` (how the maps were made, and their
closed-loop score on the cycle).
"""

from __future__ import annotations

import time
from pathlib import Path

from ..controllers.files import make_set, save_element, save_set
from ..fileio import write_json_atomic
from ..signals import ACTUATORS
from .calibrate import StaticResult, calibrate
from .settings import StaticSettings


def score_maps(fmu, result: StaticResult, cycle: str) -> dict:
    """Closed-loop float run of the maps (pure feedforward) on the engine over ``cycle``."""
    from ..closedloop import closed_loop_score

    ecu = make_set(result.set_name, result.maps)
    return closed_loop_score(fmu, ecu.reference(), cycle)


def write_result(result: StaticResult, out_dir, summary: dict) -> dict:
    """Write maps, set and report into ``out_dir``; returns ``{"maps": {...}, "set": ..., "report": ...}``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for a in ACTUATORS:
        m = result.maps[a]
        files[a] = f"{m.name}.json"
        save_element(m, out / files[a])
    set_file = f"{result.set_name}.json"
    save_set(make_set(result.set_name, result.maps), out / set_file, files)
    report_file = f"{result.set_name}_report.json"
    write_json_atomic(out / report_file, {**result.report, **summary})
    return {"maps": files, "set": set_file, "report": report_file}


def run_static(fmu, engine: str, settings: StaticSettings, out_dir, closed_loop: bool = True,
               progress=None) -> dict:
    """Calibrate, score in closed loop, write; the JSON summary of ``dyncal static``."""
    t0 = time.perf_counter()
    result = calibrate(fmu, engine, settings, progress=progress)
    t_cal = time.perf_counter() - t0
    summary = {"calibration_seconds": round(t_cal, 3)}
    if closed_loop:
        if progress:
            progress(f"closed loop: maps on the engine over the {settings.cycle}")
        summary["closed_loop"] = score_maps(fmu, result, settings.cycle)
    files = write_result(result, out_dir, summary)
    r = result.report
    return {"grid": r["grid"], "variant": r["variant"], "engine": r["engine"], "cycle": r["cycle"],
            "filled_cells": r["filled_cells"], "model_fit": r["model_fit"], "limits": r["limits"],
            "verification": r["verification"], "speed_axis_rpm": r["speed_axis_rpm"],
            "torque_axis_nm": r["torque_axis_nm"], "set_name": result.set_name, "files": files,
            "output": str(out_dir), **summary}
