# Tests of `dyncal static` on the real engine FMU: maps, torque at the cells, smoothness, fill, limits, bad input.
from __future__ import annotations

import json

import numpy as np
import pytest

from dyncal_gen.controllers import load_element, load_set
from dyncal_gen.signals import ACTUATORS

SMALL = ("--grid", "6x6", "--doe-points", "48")


@pytest.fixture(scope="module")
def pointwise(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("static_pw")
    proc = cli("static", *SMALL, "--variant", "pointwise", "-o", str(out), "--json", check=True)
    return out, json.loads(proc.stdout)


@pytest.fixture(scope="module")
def cycle_weighted(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("static_cw")
    proc = cli("static", *SMALL, "--variant", "cycle-weighted", "--no-closed-loop", "-o", str(out), "--json",
               check=True)
    return out, json.loads(proc.stdout)


def _report(out, summary):
    return json.loads((out / summary["files"]["report"]).read_text())


def test_summary_fields_and_files(pointwise):
    out, s = pointwise
    assert s["grid"] == [6, 6] and s["variant"] == "pointwise"
    assert s["seconds"] > 0
    fc = s["filled_cells"]
    assert fc["count"] == len(fc["cells"]) > 0
    for name in ("tq_brk", "phi", "log_nox", "log_pm"):
        assert 0 < s["model_fit"][name]["r2_percent_min"] <= 100
    cl = s["closed_loop"]
    for key in ("fuel_economy_nm_per_mg", "nox_mean_ppm", "pm_mean_gph", "torque_rmse_nm"):
        assert np.isfinite(cl[key])
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*s["files"]["maps"].values(), s["files"]["set"], s["files"]["report"]])


def test_maps_load_back_as_an_ecu_set(pointwise):
    out, s = pointwise
    ecu = load_set(out / s["files"]["set"])
    assert ecu.name == "static_pointwise"
    for act in ACTUATORS:
        m = load_element(out / s["files"]["maps"][act])
        assert m.kind == "lookup" and m.output.signal == act
        assert [p.signal for p in m.inputs] == ["n_eng", "tq_dem"]
        assert m.values.shape == (6, 6) and np.all(np.isfinite(m.values))
        assert np.allclose(m.axes[1].breakpoints, s["torque_axis_nm"], atol=1e-3)
        assert m.provenance["filled_cells"]["count"] == s["filled_cells"]["count"]


def test_map_meets_torque_at_its_cells_on_the_settled_engine(pointwise, engine_fmu):
    from dyncal_gen.engine import EngineSim
    from dyncal_gen.static.doe import hold_point
    from dyncal_gen.static.settings import DoeSettings

    out, s = pointwise
    maps = {a: load_element(out / s["files"]["maps"][a]) for a in ACTUATORS}
    filled = {tuple(c) for c in s["filled_cells"]["cells"]}
    speeds, torques = s["speed_axis_rpm"], s["torque_axis_nm"]
    cells = [(i, j) for i in (1, 3) for j in range(6) if (i, j) not in filled]
    assert len(cells) >= 6
    for i in (1, 3):
        row = [(a, b) for a, b in cells if a == i]
        u0 = {"n_eng": speeds[i], **{a: float(maps[a].values[row[0]]) for a in ACTUATORS}}
        with EngineSim(engine_fmu, start=u0) as sim:
            for c in row:
                u = {"n_eng": speeds[i], **{a: float(maps[a].values[c]) for a in ACTUATORS}}
                y, drift = hold_point(sim, u, DoeSettings(hold_s=8.0))
                assert abs(y["tq_brk"] - torques[c[1]]) < 0.6, (c, y["tq_brk"], torques[c[1]])


def _checkerboards(values: np.ndarray, span: float, bound: float) -> int:
    """Zig-zags: three consecutive second differences (along either axis) alternating in sign,
    each above ``bound`` of the span (one step gives two, a zig-zag over five cells three)."""
    count = 0
    for v in (values, values.T):
        d2 = np.diff(v, 2, axis=1) / span
        big = np.abs(d2) > bound
        flips = np.sign(d2[:, 1:]) * np.sign(d2[:, :-1]) < 0
        count += int((flips[:, 1:] & flips[:, :-1] & big[:, 2:] & big[:, 1:-1] & big[:, :-2]).sum())
    return count


def test_maps_are_smooth(pointwise):
    out, s = pointwise
    for act in ("soi", "egr_pos", "vgt_pos"):
        m = load_element(out / s["files"]["maps"][act])
        assert _checkerboards(m.values, m.output.hi - m.output.lo, 0.25) == 0, act


def test_checkerboard_detector_finds_one_and_ignores_a_step():
    board = np.indices((6, 6)).sum(axis=0) % 2 * 50.0
    assert _checkerboards(board, 100.0, 0.25) > 0
    step = np.where(np.arange(6) < 3, 0.0, 50.0)[None, :].repeat(6, axis=0)
    assert _checkerboards(step, 100.0, 0.25) == 0


def test_unreachable_cells_are_marked_and_filled(pointwise):
    out, s = pointwise
    rep = _report(out, s)
    reasons = s["filled_cells"]["reasons"]
    # idle speed cannot make the highest torque of the axis within the smoke limit
    assert [0, 5] in s["filled_cells"]["cells"] and "full load" in reasons["0,5"]
    feasible = np.array(rep["cells"]["feasible"], bool)
    for i, j in s["filled_cells"]["cells"]:
        assert not feasible[i, j]
    soi = load_element(out / s["files"]["maps"]["soi"]).values
    m_inj = load_element(out / s["files"]["maps"]["m_inj"]).values
    for i, j in s["filled_cells"]["cells"]:
        ok = np.flatnonzero(feasible[i])
        if ok.size:  # copied from the nearest feasible cell of its speed line
            src = ok[np.argmin(np.abs(ok - j))]
            assert soi[i, j] == soi[i, src]
        if reasons[f"{i},{j}"] == "below motoring":
            assert m_inj[i, j] == 0.0


def test_pointwise_limits_on_the_engine(pointwise):
    out, s = pointwise
    rep = _report(out, s)
    lim = s["verification"]["limits"]
    assert lim["smoke_lambda_min"]["value"] >= 1.2 * 0.99
    assert s["verification"]["max_abs_torque_error_nm"] <= 0.3 + 1e-9
    assert lim["nox_cell_max_ppm"]["limit"] == 230.0 and lim["nox_cell_max_ppm"]["met"]
    # recomputed from the measured cells: the part-load cells meet the NOx limit on the engine
    cells = np.array(rep["cells"]["feasible"], bool) & np.array(rep["cells"]["limited"], bool)
    nox = np.array([[np.nan if v is None else v for v in row] for row in rep["cells"]["measured"]["nox_true"]])
    assert cells.any() and np.nanmax(np.where(cells, nox, np.nan)) <= 230.0 * 1.01
    assert s["verification"]["limit_relaxed_cells"] == []


def test_closed_loop_tracks_torque(pointwise):
    cl = pointwise[1]["closed_loop"]
    assert cl["cycle"] == "eudc" and cl["samples"] > 3000
    assert cl["torque_rmse_percent_of_range"] < 3.0


def test_cycle_weighted_meets_its_totals(cycle_weighted):
    from dyncal_gen.cycles import operating_trajectory
    from dyncal_gen.static import residence_weights

    out, s = cycle_weighted
    rep = _report(out, s)
    assert s["variant"] == "cycle-weighted" and "closed_loop" not in s
    w = np.array(rep["cells"]["weights"], float)
    traj = operating_trajectory("eudc")
    assert np.allclose(w, residence_weights(s["speed_axis_rpm"], s["torque_axis_nm"], traj.n_eng, traj.tq_dem),
                       atol=1e-6)
    feasible = np.array(rep["cells"]["feasible"], bool)
    for key, limit_key, lim in (("nox_true", "nox_cycle_mean_ppm", 127.0), ("pm", "pm_cycle_mean_gph", 2.15)):
        meas = np.array([[np.nan if v is None else v for v in row] for row in rep["cells"]["measured"][key]])
        total = float(np.sum(np.where(feasible, w * np.nan_to_num(meas), 0.0)))
        assert total == pytest.approx(s["verification"]["limits"][limit_key]["value"], rel=1e-3)
        assert total <= lim * 1.01, (key, total)
    assert all(c["met"] for c in s["verification"]["limits"].values())


def test_same_inputs_same_maps(cli, pointwise, tmp_path):
    out, s = pointwise
    proc = cli("static", *SMALL, "--no-closed-loop", "-o", str(tmp_path), "--json", check=True)
    again = json.loads(proc.stdout)
    for act in ACTUATORS:
        f = s["files"]["maps"][act]
        assert (tmp_path / f).read_bytes() == (out / f).read_bytes()
    assert again["filled_cells"] == s["filled_cells"]


@pytest.mark.parametrize("args, needle", [
    (("--grid", "16by16"), "--grid"),
    (("--grid", "2x16"), "3..64"),
    (("--variant", "sumwise"), "variant"),
    (("--cycle", "no-such-cycle"), "no-such-cycle"),
    (("--speed-range", "4000:800"), "--speed-range"),
    (("--nox-limit", "-3"), "--nox-limit"),
    (("--engine", "no-such-engine"), "no-such-engine"),
])
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, args, needle):
    from dyncal_gen.cli import main

    out = tmp_path / "maps"
    rc = main(["static", *args, "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err
    assert not out.exists()


def test_bad_input_from_the_shell(cli, tmp_path):
    proc = cli("static", "--grid", "16by16", "-o", str(tmp_path / "maps"))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


@pytest.mark.parametrize("variant, limit, needle", [
    ("pointwise", "5", "point-wise NOx limit 5 ppm"),
    ("cycle-weighted", "5", "cycle mean NOX limit 5 ppm"),
])
def test_infeasible_limit_says_which_and_by_how_much(cli, tmp_path, variant, limit, needle):
    out = tmp_path / "maps"
    proc = cli("static", "--grid", "4x4", "--doe-points", "32", "--variant", variant, "--nox-limit", limit,
               "--no-closed-loop", "-o", str(out))
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip()
    assert len(line.splitlines()) == 1 and needle in line and "over by" in line
    assert not out.exists()
