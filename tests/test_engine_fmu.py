# The virtual engine FMU, run through fmpy: standard conformance, determinism, physical directions.
from __future__ import annotations

import numpy as np
import pytest

from dyncal_gen.engine import EngineSim, settle, simulate

BASE = dict(n_eng=2000.0, m_inj=20.0, soi=-6.0, egr_pos=0.0, vgt_pos=60.0)


def hold(n, **changes):
    """Input arrays of n samples at BASE, with (before, after) pairs stepping at sample 50."""
    k = np.arange(n)
    out = {}
    for name, value in {**BASE, **changes}.items():
        if isinstance(value, tuple):
            out[name] = np.where(k < 50, float(value[0]), float(value[1]))
        else:
            out[name] = np.full(n, float(value))
    return out


def test_fmpy_validate_finds_no_problem(engine_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(engine_fmu)) == []


def test_fmpy_simulate_fmu_runs_the_engine(engine_fmu):
    import fmpy

    inputs = np.array([(0.0, 1500.0, 15.0), (5.0, 1500.0, 25.0)],
                      dtype=[("time", float), ("n_eng", float), ("m_inj", float)])
    res = fmpy.simulate_fmu(str(engine_fmu), stop_time=10.0, output_interval=0.1, input=inputs,
                            output=["tq_brk", "p_boost", "nox_true"])
    assert np.all(np.isfinite(res["tq_brk"]))
    assert res["tq_brk"][-1] > res["tq_brk"][10] + 20.0     # more fuel, more torque


def test_two_runs_give_identical_outputs(engine_fmu):
    rng = np.random.default_rng(3)
    u = hold(300)
    u["m_inj"] = rng.uniform(5, 40, 300)
    u["vgt_pos"] = rng.uniform(30, 90, 300)
    a = simulate(engine_fmu, u)
    b = simulate(engine_fmu, u)
    for key in a:
        assert a[key].tobytes() == b[key].tobytes(), key


def test_measurement_noise_is_seeded(engine_fmu):
    u = hold(100)
    a = simulate(engine_fmu, u, parameters={"noise_on": 1, "noise_seed": 7})
    b = simulate(engine_fmu, u, parameters={"noise_on": 1, "noise_seed": 7})
    c = simulate(engine_fmu, u, parameters={"noise_on": 1, "noise_seed": 8})
    clean = simulate(engine_fmu, u)
    assert a["tq_brk"].tobytes() == b["tq_brk"].tobytes()
    assert not np.array_equal(a["tq_brk"], c["tq_brk"])
    noise = a["tq_brk"] - clean["tq_brk"]
    assert 0.2 < np.std(noise) < 1.0            # sigma_tq = 0.5 Nm in passenger-1.5l
    assert np.array_equal(a["nox_true"], clean["nox_true"])   # the true signal stays clean


def rise_time(t, y, k0):
    y0, y1 = y[k0 - 1], y[-1]
    frac = (y[k0:] - y0) / (y1 - y0)
    return t[k0 + np.argmax(frac >= 0.9)] - t[k0 + np.argmax(frac >= 0.1)]


def test_fuel_step_raises_boost_with_turbo_lag(engine_fmu):
    r = simulate(engine_fmu, hold(250, m_inj=(8, 30)))
    assert r["p_boost"][-1] > r["p_boost"][49] + 30.0
    assert 0.3 <= rise_time(r["time_s"], r["p_boost"], 50) <= 3.0


def test_closing_vgt_raises_boost(engine_fmu):
    r = simulate(engine_fmu, hold(200, vgt_pos=(60, 30)))
    assert r["p_boost"][-1] > r["p_boost"][49] + 20.0


def test_opening_egr_raises_egr_rate_lowers_nox_raises_pm(engine_fmu):
    r = simulate(engine_fmu, hold(250, vgt_pos=40, egr_pos=(0, 60)))
    before, after = 49, -1
    assert r["egr_rate"][after] > r["egr_rate"][before] + 5.0
    assert r["nox_true"][after] < 0.8 * r["nox_true"][before]
    assert r["pm"][after] > r["pm"][before]
    assert r["m_inj"][after] == r["m_inj"][before]


def test_advancing_soi_raises_nox(engine_fmu):
    r = simulate(engine_fmu, hold(150, soi=(-6, -12)))
    assert r["nox_true"][-1] > 1.2 * r["nox_true"][49]


@pytest.mark.parametrize("n_eng", [1750.0, 2000.0, 2500.0])
def test_full_load_torque_in_passenger_car_range(engine_fmu, n_eng):
    best = max(settle(engine_fmu, dict(BASE, n_eng=n_eng, m_inj=45.0, vgt_pos=v))["tq_brk"]
               for v in (40.0, 50.0, 60.0))
    assert 230.0 <= best <= 320.0


def _shift_estimate(x, y, max_lag):
    """Lag (samples) of y behind x maximising the correlation of their differences."""
    dx, dy = np.diff(x), np.diff(y)
    scores = [np.dot(dx[: len(dx) - k], dy[k:]) for k in range(max_lag)]
    return int(np.argmax(scores))


def test_nox_analyser_delays_by_the_configured_transport_delay(engine_fmu):
    rng = np.random.default_rng(5)
    u = hold(600)
    u["m_inj"] = np.repeat(rng.uniform(8, 35, 30), 20)     # 2 s holds
    for delay in (3.8, 2.0):
        r = simulate(engine_fmu, u, parameters={"nox_delay": delay, "nox_tau": 0.0})
        k = int(round(delay / 0.1))
        assert _shift_estimate(r["nox_true"], r["nox"], 80) == k
        # without the lag, the analyser shows exactly the port signal of `delay` ago (within a substep)
        np.testing.assert_allclose(r["nox"][k + 1:], r["nox_true"][1:-k], rtol=0.05, atol=1.0)
    lagged = simulate(engine_fmu, u)          # default: 3.8 s delay and a 0.8 s lag
    assert _shift_estimate(lagged["nox_true"], lagged["nox"], 80) in range(38, 38 + 12)


def test_airpath_mode_tracks_boost_and_egr_setpoints(v6_fmu):
    point = dict(n_eng=2000.0, m_inj=30.0, soi=-6.0, egr_pos=0.0, vgt_pos=60.0,
                 p_boost_sp=160.0, egr_rate_sp=12.0)
    r = settle(v6_fmu, point, parameters={"airpath_mode": 1}, max_time=60.0)
    assert abs(r["p_boost"] - 160.0) < 2.0
    assert abs(r["egr_rate"] - 12.0) < 1.0


def test_parameters_are_fixed_after_initialisation(engine_fmu):
    with EngineSim(engine_fmu) as sim:
        with pytest.raises(Exception):
            sim._fmu.setReal([sim.variables["V_d"].valueReference], [1.0])
