# Controller/map file formats (round trip, refusals) and the float64 reference implementations.
from __future__ import annotations

import json

import numpy as np
import pytest

from dyncal_gen.controllers import (Axis, LookupMap, PIController, Port, load_element, load_set,
                                    save_element, save_set, volterra_eq314)
from dyncal_gen.controllers import examples as ex
from dyncal_gen.controllers.hammerstein import HammersteinWienerController, InputNonlinearity, LinearBlock
from dyncal_gen.errors import UserInputError


def _write(tmp_path, doc, name="c.json"):
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize("make", [lambda: ex.demo_volterra("m_inj"), ex.demo_hw_vgt,
                                  lambda: ex.demo_map("soi"), ex.demo_torque_curve, ex.demo_pi_boost])
def test_round_trip_gives_same_document_and_bytes(tmp_path, make):
    el = make()
    p1 = save_element(el, tmp_path / "a.json")
    back = load_element(p1)
    p2 = save_element(back, tmp_path / "b.json")
    assert p1.read_bytes() == p2.read_bytes()
    assert back.to_dict() == el.to_dict()


def test_eq314_has_nine_monomials_without_y_squared():
    c = ex.demo_volterra("m_inj")
    assert len(c.terms) == 9
    powers = {t.powers for t in c.terms}
    assert (0, 0, 2) not in powers and (0, 0, 1) in powers and (1, 0, 1) in powers
    assert [r.lag for r in c.regressors] == [1, 1, 1]


def test_volterra_reference_matches_hand_computed_recursion():
    theta = [0.1, 0.5, -0.2, 0.6, 0.05, -0.03, 0.02, 0.04, -0.01]
    c = volterra_eq314("m", Port.make("m_inj"), theta)
    ref = c.reference()
    ref.init()
    tq, n = [100.0, 300.0, 300.0, 50.0], [1500.0, 2500.0, 3000.0, 3000.0]
    y_prev = 0.0       # initial output = norm centre -> normalised 0
    u1p, u2p = (tq[0] - 200) / 300, (n[0] - 2500) / 2500   # first step primes the history
    for k in range(4):
        got = float(ref.step({"tq_dem": tq[k], "n_eng": n[k]})["m_inj"])
        mono = [1, u1p, u2p, y_prev, u1p**2, u1p * u2p, u1p * y_prev, u2p**2, u2p * y_prev]
        y = min(max(sum(t * m for t, m in zip(theta, mono)), -1.0), 1.0)
        assert got == pytest.approx(40.0 + 40.0 * y, abs=1e-12)
        y_prev, u1p, u2p = y, (tq[k] - 200) / 300, (n[k] - 2500) / 2500


def test_volterra_output_is_clipped_to_range_and_lanes_are_independent():
    c = volterra_eq314("m", Port.make("m_inj", 0.0, 60.0), [5.0, 0, 0, 0, 0, 0, 0, 0, 0])
    ref = c.reference()
    out = ref.step({"tq_dem": np.array([0.0, 400.0]), "n_eng": np.array([900.0, 3000.0])})["m_inj"]
    assert out.tolist() == [60.0, 60.0]


def test_map_reference_is_exact_at_breakpoints_bilinear_between_and_flat_outside():
    m = ex.demo_map("egr_pos")
    ref = m.reference()
    n_bp, tq_bp = m.axes[0].breakpoints, m.axes[1].breakpoints
    assert float(ref.step({"n_eng": n_bp[3], "tq_dem": tq_bp[5]})["egr_pos"]) == pytest.approx(m.values[3, 5])
    mid = float(ref.step({"n_eng": 0.5 * (n_bp[3] + n_bp[4]), "tq_dem": 0.5 * (tq_bp[5] + tq_bp[6])})["egr_pos"])
    assert mid == pytest.approx(m.values[3:5, 5:7].mean())
    low = float(ref.step({"n_eng": 0.0, "tq_dem": -100.0})["egr_pos"])
    assert low == pytest.approx(m.values[0, 0])
    high = float(ref.step({"n_eng": 5000.0, "tq_dem": 500.0})["egr_pos"])
    assert high == pytest.approx(m.values[-1, -1])


def test_hw_reference_linear_block_reaches_its_static_gain():
    lb = LinearBlock((0.2, 0.1), (-0.5,), 1)
    nl = InputNonlinearity((), (), (), linear=1.0, offset=0.0)
    c = HammersteinWienerController("h", (Port.make("tq_dem"),), Port.make("egr_pos"), (nl,), (lb,),
                                    (-5.0, 5.0), (-5.0, 5.0))
    ref = c.reference()
    for _ in range(200):
        y = float(ref.step({"tq_dem": 350.0})["egr_pos"])   # x = 0.5 normalised
    gain = (0.2 + 0.1) / (1 - 0.5)
    assert y == pytest.approx(50.0 + 50.0 * 0.5 * gain, abs=1e-9)


def test_pi_reference_does_not_wind_up():
    pi = ex.demo_pi_boost()
    ref = pi.reference()
    for _ in range(500):      # boost far below set-point: vanes close to the lower limit
        u = float(ref.step({"p_boost_sp": 300.0, "p_boost": 120.0})["vgt_pos"])
    assert u == 20.0
    # once the error reverses, the command leaves the limit immediately (no stored wind-up)
    u = float(ref.step({"p_boost_sp": 120.0, "p_boost": 300.0})["vgt_pos"])
    assert u > 20.0 + abs(pi.kp) * 100


def test_sets_load_from_files_and_step_every_actuator(tmp_path):
    s = ex.demo_dynamic_set()
    files = {}
    for a, e in s.elements.items():
        save_element(e, tmp_path / f"{e.name}.json")
        files[a] = f"{e.name}.json"
    save_set(s, tmp_path / "set.json", files)
    back = load_set(tmp_path / "set.json")
    assert sorted(back.elements) == ["egr_pos", "m_inj", "soi", "vgt_pos"]
    ref = back.reference()
    ref.init()
    out = ref.step({"n_eng": 1800.0, "tq_dem": 150.0})
    assert set(out) == {"m_inj", "soi", "egr_pos", "vgt_pos"}
    assert 0.0 <= float(out["m_inj"]) <= 80.0


def _base_doc():
    return ex.demo_volterra("m_inj").to_dict()


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d.update(format="other"), "format"),
    (lambda d: d.update(version=7), "version"),
    (lambda d: d.update(name="int"), "name"),
    (lambda d: d.update(name="m inj; system()"), "name"),
    (lambda d: d["inputs"][0].update(signal="torque"), "inputs[0].signal"),
    (lambda d: d["inputs"][0].update(range=[-500.0, 500.0]), "inputs[0].range"),
    (lambda d: d["output"].update(range=[10.0, 5.0]), "output.range"),
    (lambda d: d["terms"][2].update(coefficient="a lot"), "terms[2].coefficient"),
    (lambda d: d["terms"][4].update(powers=[1, 1, 2]), "terms[4].powers"),
    (lambda d: d["terms"][1].update(powers=[0, 0, 0]), "terms[1].powers"),
    (lambda d: d["regressors"][0].update(signal="pm"), "regressors[0].signal"),
    (lambda d: d["regressors"][2].update(lag=0), "regressors[2].lag"),
    (lambda d: d.pop("terms"), "terms"),
])
def test_bad_polynomial_files_are_refused_naming_file_and_field(tmp_path, mutate, field):
    doc = _base_doc()
    mutate(doc)
    p = _write(tmp_path, doc)
    with pytest.raises(UserInputError) as info:
        load_element(p)
    assert info.value.source == str(p)
    assert info.value.field == field
    assert "expected" in str(info.value) or "reserved" in str(info.value)


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d["axes"][0].update(breakpoints=[600.0, 500.0] + [700.0 + k for k in range(14)]),
     "axes[0].breakpoints[1]"),
    (lambda d: d["values"][3].__setitem__(2, 1000.0), "values[3][2]"),
    (lambda d: d["values"].pop(), "values"),
    (lambda d: d["axes"][1].update(even={"start": -50.0, "step": 0.0, "count": 16}), "axes[1].even.step"),
])
def test_bad_map_files_are_refused(tmp_path, mutate, field):
    doc = ex.demo_map("egr_pos").to_dict()
    mutate(doc)
    p = _write(tmp_path, doc)
    with pytest.raises(UserInputError) as info:
        load_element(p)
    assert info.value.field == field


def test_unstable_linear_block_and_non_json_are_refused(tmp_path):
    doc = ex.demo_hw_vgt().to_dict()
    doc["linear_block"][0]["f"] = [-2.1, 1.2]
    with pytest.raises(UserInputError, match="stable"):
        load_element(_write(tmp_path, doc))
    bad = tmp_path / "x.json"
    bad.write_text("{not json")
    with pytest.raises(UserInputError, match="not valid JSON"):
        load_element(bad)
    with pytest.raises(UserInputError, match="file not found"):
        load_element(tmp_path / "missing.json")


def test_set_refuses_wrong_actuator(tmp_path):
    s = ex.demo_static_set()
    files = {}
    for a, e in s.elements.items():
        save_element(e, tmp_path / f"{e.name}.json")
        files[a] = f"{e.name}.json"
    files["soi"] = files["egr_pos"]
    save_set(s, tmp_path / "set.json", files)
    with pytest.raises(UserInputError, match="commands 'egr_pos', not 'soi'"):
        load_set(tmp_path / "set.json")


def test_pi_requires_same_unit_for_setpoint_and_measurement(tmp_path):
    doc = ex.demo_pi_boost().to_dict()
    doc["inputs"][1]["signal"] = "egr_rate"
    doc["inputs"][1]["range"] = [0.0, 80.0]
    with pytest.raises(UserInputError) as info:
        load_element(_write(tmp_path, doc))
    assert info.value.field == "inputs"


def test_custom_axes_and_even_axis_spacing():
    a = Axis.evenly(-50.0, 450.0, 11)
    assert a.to_dict() == {"even": {"start": -50.0, "step": 50.0, "count": 11}}
    m = LookupMap("c", (Port.make("tq_dem"),), Port.make("m_inj"), (a,), np.linspace(0, 80, 11))
    assert float(m.reference().step({"tq_dem": 75.0})["m_inj"]) == pytest.approx(20.0)
    assert isinstance(ex.demo_pi_boost(), PIController)
