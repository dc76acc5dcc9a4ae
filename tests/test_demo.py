# `dyncal demo`: the newcomer's first command runs, writes its files and reports the stages to follow.
from __future__ import annotations

import json

import pytest


def test_quick_demo_drives_the_eudc_and_writes_its_files(cli, tmp_path):
    out = tmp_path / "demo"
    proc = cli("demo", "--quick", "-o", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert {"engine.fmu", "eudc.csv", "eudc_fixed_settings.csv", "eudc_fixed_settings.png",
            "summary.json"} <= set(s["files"])
    d = s["stages"]["drive"]
    assert 3.0 < d["fuel_economy_nm_per_mg"] < 6.0
    assert d["torque_rmse_nm"] < 6.0
    assert s["stages_to_follow"][0] == "optimise"
    assert json.loads((out / "summary.json").read_text())["stages"]["drive"] == d
    assert "[1/3] engine" in proc.stderr        # progress goes to stderr when --json owns stdout


@pytest.mark.slow
def test_full_demo_runs_every_existing_stage(cli, tmp_path):
    out = tmp_path / "demo"
    proc = cli("demo", "-o", str(out), "--json", timeout=1800)
    assert proc.returncode == 0, proc.stderr
    st = json.loads(proc.stdout)["stages"]
    assert set(st) == {"engine", "cycle", "drive", "excite", "identify", "static", "codegen"}
    assert st["identify"]["tq_brk"]["r2_percent"] > 98.4
    assert st["codegen"]["bit_exact"] is True
    assert st["static"]["closed_loop"]["torque_rmse_nm"] < 5.6
