# The transient test bed: excitation signals, plans, playing on the real FMU, MDF4 logs, delay removal.
from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from dyncal_gen.errors import UserInputError
from dyncal_gen.testbed import excitation
from dyncal_gen.testbed.logs import read_mdf4
from dyncal_gen.testbed.plan import TestPlan, build_plan

from dyncal_gen.testbed.plan import SHIPPED_PLANS as PLANS


def test_aprbs_is_seeded_bounded_and_holds():
    a = excitation.aprbs(2000, -12.0, 0.0, 10, 50, np.random.default_rng(4))
    b = excitation.aprbs(2000, -12.0, 0.0, 10, 50, np.random.default_rng(4))
    c = excitation.aprbs(2000, -12.0, 0.0, 10, 50, np.random.default_rng(5))
    assert a.tobytes() == b.tobytes() and not np.array_equal(a, c)
    assert a.min() >= -12.0 and a.max() <= 0.0
    change = np.flatnonzero(np.diff(a)) + 1
    holds = np.diff(np.concatenate([[0], change]))
    assert holds.min() >= 10 and holds.max() <= 50
    assert len(np.unique(a)) > 40                    # amplitude modulated, not binary


def test_prbs_is_binary_and_chirp_sweeps():
    p = excitation.prbs(500, 20.0, 80.0, 5, 20, np.random.default_rng(0))
    assert set(np.unique(p)) == {20.0, 80.0}
    c = excitation.chirp(1000, 0.0, 1.0, 0.05, 1.0, 0.1)
    crossings = np.flatnonzero(np.diff(np.sign(c - 0.5)))
    first, last = np.diff(crossings[:5]).mean(), np.diff(crossings[-5:]).mean()
    assert last < first / 5                          # the period shrinks as frequency rises


def test_alternating_holds_follow_the_chapter_6_pattern():
    r = excitation.alternating_holds(4 * 40 * 3, 40, np.random.default_rng(2))
    points = {c: v[::40] for c, v in r.items()}
    for k in range(1, len(points["n_eng"])):
        changed = {c for c in points if points[c][k] != points[c][k - 1]}
        expected = set(excitation.ALTERNATING_PATTERN[k % 4])
        assert changed == expected, (k, changed)


def test_limits_from_maps_follow_eq_6_1():
    lo, hi = np.array([100.0, 150.0]), np.array([200.0, 160.0])
    out = excitation.scale_into_limits(np.array([0.5, 1.0]), lo, hi)
    np.testing.assert_allclose(out, [150.0, 160.0])
    with pytest.raises(UserInputError):
        excitation.scale_into_limits(np.array([0.5]), 10.0, 5.0)


AIRPATH_SPEC = """
[excite]
duration_s = 80.0
seed = 3
fuel = "torque-loop"
profile = "channels"
[channels.n_eng]
signal = "alternating"
period_s = 4.0
min = 800.0
max = 2500.0
[channels.tq_dem]
signal = "alternating"
period_s = 4.0
min = 20.0
max = 300.0
[channels.p_boost_sp]
signal = "alternating"
period_s = 4.0
map = "p_cal"
below = 50.0
above = 50.0
floor = 105.0
ceiling = 300.0
[channels.egr_rate_sp]
signal = "alternating"
period_s = 4.0
map = "egr_cal"
floor = 0.0
above = 10.0
ceiling = 55.0
[maps.p_cal]
n_eng = [800.0, 2500.0]
tq_dem = [0.0, 400.0]
values = [[105.0, 150.0], [120.0, 260.0]]
[maps.egr_cal]
n_eng = [800.0, 2500.0]
tq_dem = [0.0, 400.0]
values = [[40.0, 10.0], [30.0, 0.0]]
"""


def test_airpath_plan_keeps_setpoints_inside_the_calibration_limits(tmp_path):
    spec = tmp_path / "airpath.toml"
    spec.write_text(AIRPATH_SPEC)
    plan = build_plan(spec)
    ch = plan.channels
    assert plan.airpath and plan.fuel == "torque-loop"
    n, t = ch["n_eng"], ch["tq_dem"]
    a, b = (n - 800) / 1700, t / 400          # bilinear in the [maps.p_cal] table
    p_cal = 105 + 15 * a + 45 * b + 95 * a * b
    assert np.all(ch["p_boost_sp"] >= np.maximum(105, p_cal - 50) - 1e-9)
    assert np.all(ch["p_boost_sp"] <= np.minimum(300, p_cal + 50) + 1e-9)
    assert np.all(ch["egr_rate_sp"] >= 0) and np.all(ch["egr_rate_sp"] <= 55)
    # every fourth point holds speed, load and boost and moves only EGR
    k = np.arange(40, 800, 40)
    moved_only_egr = [(ch["n_eng"][i] == ch["n_eng"][i - 1]) and (ch["egr_rate_sp"][i] != ch["egr_rate_sp"][i - 1])
                      for i in k[::4]]
    assert all(moved_only_egr)


def test_plan_csv_round_trip_and_refusals(tmp_path):
    plan = build_plan(PLANS / "fueling_aprbs.toml", {"n_eng": np.full(100, 1500.0), "tq_dem": np.full(100, 50.0)})
    path = plan.to_csv(tmp_path / "plan.csv")
    back = TestPlan.read_csv(path)
    assert back.fuel == "torque-loop" and back.seed == 1
    np.testing.assert_allclose(back.channels["soi"], plan.channels["soi"], rtol=1e-5)
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,soi,turbo_whistle\n0,1,2\n0.1,1,2\n")
    with pytest.raises(UserInputError, match="turbo_whistle"):
        TestPlan.read_csv(bad)
    bad.write_text("time_s,soi\n0,1\n0,1\n")
    with pytest.raises(UserInputError, match="time_s"):
        TestPlan.read_csv(bad)


def test_excite_runs_the_fueling_plan_on_the_fmu(cli, tmp_path, fueling_run):
    out = tmp_path / "run"
    proc = cli("excite", str(PLANS / "fueling_aprbs.toml"), "-o", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s["samples"] == 3000
    # the engine's analyser: 3.8 s transport delay (+ 0.8 s lag, which stays in the dynamics)
    assert abs(s["delays"]["nox"]["samples"] - 38) <= 1
    assert s["train_samples"] + s["validation_samples"] == 3000 - s["delays"]["nox"]["samples"]
    mdf = read_mdf4(out / "log.mf4")
    csv = np.genfromtxt(out / "log.csv", delimiter=",", names=True)
    for name in ("tq_brk", "m_inj", "soi", "nox", "nox_true", "pm"):
        np.testing.assert_allclose(mdf[name], csv[name], rtol=1e-8, atol=1e-9)
    # the fuel loop tracked the EUDC torque
    err = csv["tq_brk"] - csv["tq_dem"]
    assert np.sqrt(np.mean(err ** 2)) < 8.0
    # same plan, same bytes (the session's run of the same plan went through the API)
    assert (out / "log.csv").read_bytes() == (fueling_run[0] / "log.csv").read_bytes()


def test_excite_refuses_an_unknown_channel(cli, tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text(textwrap.dedent("""
        [excite]
        duration_s = 10.0
        profile = "eudc"
        [channels.turbo_whistle]
        signal = "aprbs"
        min = 0.0
        max = 1.0
    """))
    proc = cli("excite", str(spec), "-o", str(tmp_path / "out"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "channels.turbo_whistle" in proc.stderr and str(spec) in proc.stderr
    assert not (tmp_path / "out").exists()
