# Tests of drive cycles, random torque steps, CSV cycles, the backward vehicle model and `dyncal cycle`.
from __future__ import annotations

import dataclasses
import json
import math
from importlib import resources

import numpy as np
import pytest

from dyncal_gen.cycles import (CYCLE_NAMES, Trajectory, load_vehicle, operating_trajectory,
                               speed_trace)
from dyncal_gen.cycles.vehicle import engine_demand, vehicle_from_dict
from dyncal_gen.errors import UserInputError

# The regulation's mode boundaries (UNECE R83 Annex 4a, Appendix 1), written out here from the
# regulation's tables independently of the generator's data file: (cumulative time s, speed km/h)
# at the end of each operation. Between two boundaries the speed is linear in time.
UDC_BOUNDARIES = [
    (0, 0), (11, 0),            # op 1 idle
    (15, 15), (23, 15),         # op 2 accel 1.04 m/s^2, op 3 steady 15
    (25, 10), (28, 0),          # op 4 decel, op 5 decel clutch disengaged
    (49, 0),                    # op 6 idle
    (54, 15), (56, 15),         # op 7 accel, op 8 gear change
    (61, 32), (85, 32),         # op 9 accel, op 10 steady 32
    (93, 10), (96, 0),          # op 11 decel, op 12 decel clutch disengaged
    (117, 0),                   # op 13 idle
    (122, 15), (124, 15),       # op 14 accel, op 15 gear change
    (133, 35), (135, 35),       # op 16 accel, op 17 gear change
    (143, 50), (155, 50),       # op 18 accel, op 19 steady 50
    (163, 35), (176, 35),       # op 20 decel, op 21 steady 35
    (178, 35),                  # op 22 gear change
    (185, 10), (188, 0),        # op 23 decel, op 24 decel clutch disengaged
    (195, 0),                   # op 25 idle
]
EUDC_BOUNDARIES = [
    (0, 0), (20, 0),            # op 1 idle
    (25, 15), (27, 15),         # op 2 accel, op 3 gear change
    (36, 35), (38, 35),         # op 4 accel, op 5 gear change
    (46, 50), (48, 50),         # op 6 accel, op 7 gear change
    (61, 70), (111, 70),        # op 8 accel 0.43, op 9 steady 70
    (119, 50), (188, 50),       # op 10 decel -0.69, op 11 steady 50
    (201, 70), (251, 70),       # op 12 accel 0.43, op 13 steady 70
    (286, 100), (316, 100),     # op 14 accel 0.24, op 15 steady 100
    (336, 120), (346, 120),     # op 16 accel 0.28, op 17 steady 120
    (362, 80), (370, 50),       # op 18 decel -0.69, op 19 decel -1.04
    (380, 0), (400, 0),         # op 20 decel clutch disengaged -1.39, op 21 idle
]


def _nedc_boundaries():
    points = []
    for i in range(4):
        points += [(t + 195 * i, v) for t, v in UDC_BOUNDARIES[(1 if i else 0):]]
    points += [(t + 780, v) for t, v in EUDC_BOUNDARIES[1:]]
    return points


@pytest.mark.parametrize("name, boundaries, duration", [
    ("udc", UDC_BOUNDARIES, 195.0),
    ("eudc", EUDC_BOUNDARIES, 400.0),
    ("nedc", _nedc_boundaries(), 1180.0),
])
def test_modal_cycle_matches_regulation_table(name, boundaries, duration):
    t, v = speed_trace(name)
    assert t[0] == 0.0 and t[-1] == duration
    assert t.size == int(duration * 10) + 1
    np.testing.assert_allclose(np.diff(t), 0.1, atol=1e-9)
    bt = np.array([b[0] for b in boundaries], dtype=float)
    bv = np.array([b[1] for b in boundaries], dtype=float)
    # At every mode boundary ...
    idx = np.searchsorted(t, bt - 1e-9)
    np.testing.assert_allclose(t[idx], bt, atol=1e-9)
    assert np.max(np.abs(v[idx] - bv)) <= 0.1
    # ... and at every 10 Hz sample in between (each operation is linear in time).
    assert np.max(np.abs(v - np.interp(t, bt, bv))) <= 0.1


def test_nedc_eudc_reaches_its_speeds_at_the_right_seconds():
    t, v = speed_trace("nedc")
    at = dict(zip(np.round(t, 1), v))
    for second, speed in [(780 + 61, 70), (780 + 119, 50), (780 + 201, 70), (780 + 286, 100),
                          (780 + 336, 120)]:
        assert abs(at[second] - speed) <= 0.1
    # A second before each of those the speed is still on its way there.
    for second, speed in [(780 + 61, 70), (780 + 286, 100), (780 + 336, 120)]:
        assert at[second - 1.0] < speed - 0.5


def test_cycle_maxima_and_distances():
    tu, vu = speed_trace("udc")
    te, ve = speed_trace("eudc")
    assert vu.max() == pytest.approx(50.0, abs=1e-9)
    assert ve.max() == pytest.approx(120.0, abs=1e-9)
    dist = lambda t, v: float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t))) / 3600.0  # noqa: E731
    assert dist(te, ve) == pytest.approx(6.955, abs=0.01)
    # The regulation quotes 1.013 km for the elementary urban cycle (rounded); its table
    # integrates to 1.018 km.
    assert dist(tu, vu) == pytest.approx(1.013, rel=0.01)
    tn, vn = speed_trace("nedc")
    assert dist(tn, vn) == pytest.approx(4 * dist(tu, vu) + dist(te, ve), rel=1e-9)


def test_eudc_envelope_of_default_vehicle():
    traj = operating_trajectory("eudc")
    # The thesis's engine on the EUDC: 825-2068 rpm, -29 to 169 Nm. Engine braking bottoms out
    # at the default engine's own motoring torque, about -22 Nm at 2050 rpm.
    assert 780.0 <= traj.n_eng.min() <= 850.0
    assert 1900.0 <= traj.n_eng.max() <= 2150.0
    assert -35.0 <= traj.tq_dem.min() <= -18.0
    assert 140.0 <= traj.tq_dem.max() <= 180.0
    # The engine speed never jumps (imposed-speed engine model): gear changes are ramped.
    assert np.abs(np.diff(traj.n_eng)).max() <= 100.0


def test_vehicle_model_behaviour_on_the_eudc():
    car = load_vehicle(None)
    traj = operating_trajectory("eudc", vehicle=car)
    at = {round(float(t), 1): k for k, t in enumerate(traj.time_s)}
    standstill = traj.speed_kmh == 0.0
    np.testing.assert_allclose(traj.n_eng[standstill], car.idle_speed_rpm)
    assert np.all(np.abs(traj.tq_dem[standstill]) < 1.0)
    # Braking from 120 km/h in gear: the engine is driven, limited to its motoring torque.
    k = at[350.0]
    assert traj.tq_dem[k] == pytest.approx(float(car.motoring_limit_nm(traj.n_eng[k])))
    assert traj.tq_dem[k] < car.motoring_torque_nm < 0.0  # friction grows with speed
    # Steady 120 km/h needs positive torque, more than steady 70 km/h; accelerating more still.
    assert traj.tq_dem[at[340.0]] > traj.tq_dem[at[100.0]] > 0.0
    assert traj.tq_dem[at[330.0]] > traj.tq_dem[at[340.0]]
    # The regulation's declutched deceleration (50 -> 0 km/h): the engine idles unloaded.
    assert traj.n_eng[at[376.0]] == pytest.approx(car.idle_speed_rpm)
    # Launch: the clutch slips, engine speed rises from idle to first-gear speed.
    launch = (traj.time_s > 20.0) & (traj.time_s < 25.0)
    assert np.all(np.diff(traj.n_eng[launch]) >= -1e-9)
    assert traj.n_eng[at[21.0]] == pytest.approx(car.idle_speed_rpm, abs=5.0)
    assert traj.n_eng[at[25.0]] == pytest.approx(15.0 * car.rpm_per_kmh(1), rel=1e-6)


def test_heavier_car_needs_more_torque():
    car = load_vehicle(None)
    heavy = dataclasses.replace(car, test_mass_kg=car.test_mass_kg + 400.0)
    light_tq = operating_trajectory("eudc", vehicle=car).tq_dem
    heavy_tq = operating_trajectory("eudc", vehicle=heavy).tq_dem
    assert heavy_tq.max() > light_tq.max() + 10.0
    assert car.equivalent_mass_kg(1) > car.equivalent_mass_kg(6) > car.test_mass_kg


def test_random_steps_every_35_s_in_range():
    traj = operating_trajectory("random-steps", seed=7)
    assert math.isnan(traj.speed_kmh[0]) and not traj.has_vehicle_speed
    changes = traj.time_s[1:][np.diff(traj.tq_dem) != 0.0]
    assert len(changes) == 11
    np.testing.assert_allclose(changes % 35.0, 0.0, atol=1e-9)
    assert 10.0 <= traj.tq_dem.min() and traj.tq_dem.max() <= 150.0
    assert 1100.0 <= traj.n_eng.min() and traj.n_eng.max() <= 2000.0
    # Engine speed moves at the dynamometer's ramp rate, never in a step.
    assert np.abs(np.diff(traj.n_eng)).max() <= 25.0 + 1e-9


def test_random_steps_deterministic_bytes(cli, tmp_path):
    a, b, c = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "c.csv"
    for out, seed in ((a, "5"), (b, "5"), (c, "6")):
        cli("cycle", "export", "random-steps", "--seed", seed, "-o", str(out), check=True)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()
    assert a.read_text().splitlines()[0] == "time_s,speed_kmh,n_eng,tq_dem"


def test_export_json_and_csv_round_trip(cli, tmp_path):
    out = tmp_path / "eudc.csv"
    proc = cli("cycle", "export", "eudc", "-o", str(out), "--json", check=True)
    summary = json.loads(proc.stdout)
    assert summary["name"] == "eudc" and summary["samples"] == 4001
    assert summary["duration_s"] == 400.0
    assert summary["distance_km"] == pytest.approx(6.955, abs=0.01)
    traj = Trajectory.read_csv(out)
    assert traj.samples == 4001
    assert traj.n_eng.min() == pytest.approx(summary["n_eng_min"], abs=0.01)
    assert traj.tq_dem.max() == pytest.approx(summary["tq_dem_max"], abs=0.001)
    # Writing what was read gives the same bytes.
    again = traj.to_csv(tmp_path / "again.csv")
    assert again.read_bytes() == out.read_bytes()


def test_show_json_and_plot(cli, tmp_path):
    png = tmp_path / "nedc.png"
    proc = cli("cycle", "show", "nedc", "-o", str(png), "--json", check=True)
    summary = json.loads(proc.stdout)
    assert summary["duration_s"] == 1180.0 and summary["plot"] == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_csv_cycle_resampled_to_10hz(tmp_path):
    src = tmp_path / "mine.csv"
    src.write_text("gear,time_s,speed_kmh,note\n1,0,0,a\n1,1,10,b\n2,3,30,c\n")
    t, v = speed_trace(src)
    assert t.size == 31 and t[-1] == pytest.approx(3.0)
    np.testing.assert_allclose(v[[0, 5, 10, 20, 30]], [0.0, 5.0, 10.0, 20.0, 30.0], atol=1e-9)
    traj = operating_trajectory(src)
    assert traj.name == "mine" and traj.samples == 31


BAD_CSVS = [
    ("no_time", "speed_kmh\n0\n1\n", "time_s"),
    ("no_speed", "time_s,v\n0,0\n1,1\n", "speed_kmh"),
    ("nan_time", "time_s,speed_kmh\n0,0\nnan,1\n2,2\n", "time_s"),
    ("nan_speed", "time_s,speed_kmh\n0,0\n1,nan\n2,2\n", "speed_kmh"),
    ("inf_speed", "time_s,speed_kmh\n0,0\n1,inf\n", "speed_kmh"),
    ("negative_time", "time_s,speed_kmh\n-1,0\n1,1\n", "time_s"),
    ("backwards_time", "time_s,speed_kmh\n0,0\n2,1\n1,2\n", "time_s"),
    ("repeated_time", "time_s,speed_kmh\n0,0\n1,1\n1,2\n", "time_s"),
    ("negative_speed", "time_s,speed_kmh\n0,0\n1,-3\n", "speed_kmh"),
    ("one_row", "time_s,speed_kmh\n0,0\n", "time_s"),
    ("text_cell", "time_s,speed_kmh\n0,0\n1,fast\n", "speed_kmh"),
    ("too_fast", "time_s,speed_kmh\n0,0\n60,300\n", "speed_kmh"),
]


@pytest.mark.parametrize("stem, text, column", BAD_CSVS, ids=[b[0] for b in BAD_CSVS])
def test_bad_csv_refused_by_cli(cli, tmp_path, stem, text, column):
    src = tmp_path / f"{stem}.csv"
    src.write_text(text)
    out = tmp_path / "out.csv"
    proc = cli("cycle", "export", str(src), "-o", str(out))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(src) in lines[0] and f"'{column}'" in lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def _vehicle_toml(tmp_path, drop=None, replace=None):
    text = (resources.files("dyncal_gen.cycles").joinpath("vehicles")
            .joinpath("c-segment.toml").read_text())
    lines = []
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        if key == drop:
            continue
        if replace and key == replace[0]:
            line = f"{key} = {replace[1]}"
        lines.append(line)
    path = tmp_path / "car.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("drop, replace, field", [
    ("test_mass_kg", None, "test_mass_kg"),
    ("gear_ratios", None, "gear_ratios"),
    (None, ("f2_n_per_kmh2", '"heavy"'), "f2_n_per_kmh2"),
    (None, ("wheel_radius_m", "-0.3"), "wheel_radius_m"),
    (None, ("downshift_kmh", "[13.0, 22.0, 50.0, 42.0, 55.0]"), "downshift_kmh"),
])
def test_bad_vehicle_toml_refused_by_cli(cli, tmp_path, drop, replace, field):
    car = _vehicle_toml(tmp_path, drop=drop, replace=replace)
    proc = cli("cycle", "export", "eudc", "--vehicle", str(car), "-o", str(tmp_path / "o.csv"))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(car) in lines[0] and f"'{field}'" in lines[0]
    assert "Traceback" not in proc.stderr


def test_shipped_vehicle_file_loads_like_a_user_file(tmp_path):
    car = load_vehicle(_vehicle_toml(tmp_path))
    assert dataclasses.replace(car, name="c-segment") == load_vehicle(None)
    assert car.gears == 6 and car.idle_speed_rpm == pytest.approx(800.0)


def test_vehicle_from_dict_rejects_unknown_field():
    data = {f.name: getattr(load_vehicle(None), f.name) for f in dataclasses.fields(load_vehicle(None))}
    data = {k: list(v) if isinstance(v, tuple) else v for k, v in data.items()}
    data["mass"] = 1500.0
    with pytest.raises(UserInputError, match="'mass'"):
        vehicle_from_dict(data, source="car.toml")


def test_unknown_cycle_name_and_missing_file():
    with pytest.raises(UserInputError, match="unknown cycle 'wltc'"):
        speed_trace("wltc")
    with pytest.raises(UserInputError, match="file not found"):
        operating_trajectory("no/such/cycle.csv")
    assert set(CYCLE_NAMES) == {"eudc", "nedc", "udc", "random-steps"}


def test_trajectory_read_csv_refuses_bad_files(tmp_path):
    header = "time_s,speed_kmh,n_eng,tq_dem\n"
    cases = {
        "gap": (header + "0.0,0,800,0\n0.1,0,800,0\n0.5,0,800,0\n", "time_s"),
        "overspeed": (header + "0.0,0,800,0\n0.1,0,9000,0\n", "n_eng"),
        "nan_torque": (header + "0.0,0,800,0\n0.1,0,800,nan\n", "tq_dem"),
        "mixed_speed": (header + "0.0,nan,800,0\n0.1,5,800,0\n", "speed_kmh"),
        "no_torque": ("time_s,speed_kmh,n_eng\n0.0,0,800\n0.1,0,800\n", "tq_dem"),
    }
    for stem, (text, field) in cases.items():
        path = tmp_path / f"{stem}.csv"
        path.write_text(text)
        with pytest.raises(UserInputError) as err:
            Trajectory.read_csv(path)
        assert err.value.field == field and err.value.source == str(path), stem
    ok = tmp_path / "ok.csv"
    ok.write_text(header + "0.0,nan,1500,20\n0.1,nan,1500,25\n")
    assert Trajectory.read_csv(ok).tq_dem.tolist() == [20.0, 25.0]


def test_engine_demand_direct_call_constant_speed():
    car = load_vehicle(None)
    t = np.arange(0, 201) / 10.0
    demand = engine_demand(t, np.full(t.size, 100.0), car)
    assert set(demand.gear.tolist()) == {6}
    expected_n = 100.0 * car.rpm_per_kmh(6)
    np.testing.assert_allclose(demand.n_eng, expected_n)
    road = car.f0_n + car.f1_n_per_kmh * 100 + car.f2_n_per_kmh2 * 100**2
    expected_tq = road * car.wheel_radius_m / (car.overall_ratio(6) * car.driveline_efficiency)
    np.testing.assert_allclose(demand.tq_dem, expected_tq, rtol=1e-9)


def test_shift_hysteresis_no_hunting():
    car = load_vehicle(None)
    t = np.arange(0, 601) / 10.0
    # Speed wandering around the 3 -> 4 upshift speed, starting below it: one upshift, then
    # the gear holds (the 4 -> 3 downshift speed is far below).
    v = car.upshift_kmh[2] - 1.0 + 2.0 * np.sin(2 * np.pi * t / 10.0)
    demand = engine_demand(t, v, car)
    assert demand.gear[0] == 3
    engaged = demand.gear[demand.gear > 0]
    assert np.count_nonzero(np.diff(engaged)) == 1 and engaged[-1] == 4


def test_trace_starting_at_speed_while_braking():
    car = load_vehicle(None)
    t = np.arange(0, 51) / 10.0
    v = 100.0 - 4.0 * t  # braking from 100 km/h, first sample already moving
    demand = engine_demand(t, v, car)
    assert demand.gear[0] == 6 and demand.clutch_closed[0]
    assert demand.tq_dem[0] == pytest.approx(float(car.motoring_limit_nm(demand.n_eng[0])))
