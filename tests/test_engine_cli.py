# `dyncal engine` from the command line: build/info/steady, bad input, and a foreign FMU via a port map.
from __future__ import annotations

import json
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from dyncal_gen.engine import EngineSim, PortMap
from dyncal_gen.engine.params import ENGINE_DIR

TOY = Path(__file__).parent / "data" / "toy_fmu"


def one_clean_error_line(proc, *needles):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    for n in needles:
        assert n in lines[0], lines[0]


def test_steady_prints_every_output_as_json(cli):
    proc = cli("engine", "steady", "--n-eng", "2000", "--m-inj", "20", "--soi", "-6",
               "--egr-pos", "20", "--vgt-pos", "60", "--json")
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["settled"] is True
    for name in ("tq_brk", "p_boost", "egr_rate", "lambda_o", "nox", "nox_true", "pm", "opacity", "mf_fuel"):
        assert np.isfinite(res["outputs"][name])
    assert 80 < res["outputs"]["tq_brk"] < 120


def test_build_and_info(cli, tmp_path):
    out = tmp_path / "v6.fmu"
    proc = cli("engine", "build", "--engine", "v6-3.0l", "-o", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["fmu"] == str(out)
    info = json.loads(cli("engine", "info", "--fmu", str(out), "--json", check=True).stdout)
    names = {v["name"]: v for v in info["variables"]}
    assert names["n_cyl"]["start"] == 6.0
    assert names["tq_brk"]["causality"] == "output" and names["tq_brk"]["unit"] == "Nm"


def test_unknown_engine_name(cli):
    one_clean_error_line(cli("engine", "steady", "--engine", "passenger-9.9l", "--n-eng", "2000",
                             "--m-inj", "20"), "--engine", "passenger-9.9l", "passenger-1.5l")


def _edited_engine(tmp_path, old, new):
    text = (ENGINE_DIR / "passenger-1.5l.toml").read_text()
    assert old in text
    path = tmp_path / "edited.toml"
    path.write_text(text.replace(old, new))
    return path


def test_missing_parameter(cli, tmp_path):
    path = _edited_engine(tmp_path, "V_im = 2.59e-3\n", "")
    one_clean_error_line(cli("engine", "build", "--engine", str(path), "-o", str(tmp_path / "e.fmu")),
                         str(path), "volumes.V_im", "missing")
    assert not (tmp_path / "e.fmu").exists()


def test_non_numeric_parameter(cli, tmp_path):
    path = _edited_engine(tmp_path, "J_t = 6.0e-6", 'J_t = "small"')
    one_clean_error_line(cli("engine", "steady", "--engine", str(path), "--n-eng", "2000", "--m-inj", "20"),
                         str(path), "turbine.J_t", "number")


def test_malformed_toml(cli, tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[engine\nn_cyl = 4\n")
    one_clean_error_line(cli("engine", "info", "--engine", str(path)), str(path), "TOML")


def test_existing_output_survives_a_failed_build(cli, tmp_path):
    out = tmp_path / "keep.fmu"
    out.write_bytes(b"the user's file")
    path = _edited_engine(tmp_path, "V_d = 1.5e-3", "V_d = -1.0")
    one_clean_error_line(cli("engine", "build", "--engine", str(path), "-o", str(out)), "V_d")
    assert out.read_bytes() == b"the user's file"


# ---- bring your own FMU ---------------------------------------------------------------

@pytest.fixture(scope="module")
def toy_fmu(tmp_path_factory):
    """Our foreign test FMU (own names and SI units), compiled by fmpy's CMake build."""
    from fmpy.build import build_platform_binary
    import fmpy

    root = tmp_path_factory.mktemp("toy")
    unzip = root / "toy"
    shutil.copytree(TOY, unzip)
    for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
        shutil.copy(Path(fmpy.__file__).parent / "c-code" / h, unzip / "sources" / h)
    (root / "build").mkdir()
    build_platform_binary(str(unzip), str(root / "build"))
    fmu = root / "toy.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        for p in sorted(unzip.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(unzip).as_posix())
    return fmu


PORT_MAP = """
[inputs.n_eng]
variable = "EngSpd"
scale = 9.549296585513721     # rad/s -> rpm
[inputs.m_inj]
variable = "FuelMass"
scale = 1000.0                # g -> mg
[outputs.tq_brk]
variable = "Torque_kNm"
scale = 1000.0                # kN m -> N m
[outputs.p_boost]
variable = "Boost_bar"
scale = 100.0                 # bar -> kPa
[parameters]
tau = 0.2
"""


def test_port_map_runs_a_foreign_fmu_in_canonical_units(toy_fmu, tmp_path):
    pm_path = tmp_path / "toy.toml"
    pm_path.write_text(PORT_MAP)
    pm = PortMap.load(pm_path)
    with EngineSim(toy_fmu, port_map=pm, parameters=pm.parameters,
                   start={"n_eng": 2000.0, "m_inj": 10.0}) as sim:
        assert sim.inputs == ["n_eng", "m_inj"]
        first = sim.step({"n_eng": 2000.0, "m_inj": 20.0})
        for _ in range(60):
            y = sim.step({"n_eng": 2000.0, "m_inj": 20.0})
    # toy: torque [kN m] = 0.005 * fuel [g] * 1000, first-order; 20 mg -> 100 Nm
    assert first["tq_brk"] == pytest.approx(50.0, rel=1e-9)
    assert y["tq_brk"] == pytest.approx(100.0, rel=1e-3)
    assert y["p_boost"] == pytest.approx(100.0 * (1 + 10 * 0.02), rel=1e-9)


def test_port_map_steady_from_the_cli(cli, toy_fmu, tmp_path):
    pm_path = tmp_path / "toy.toml"
    pm_path.write_text(PORT_MAP)
    proc = cli("engine", "steady", "--fmu", str(toy_fmu), "--port-map", str(pm_path),
               "--n-eng", "1500", "--m-inj", "30", "--json")
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["outputs"]["tq_brk"] == pytest.approx(150.0, rel=1e-3)
    assert set(res["inputs"]) == {"n_eng", "m_inj"}


def test_port_map_naming_a_missing_fmu_variable(cli, toy_fmu, tmp_path):
    pm_path = tmp_path / "bad.toml"
    pm_path.write_text(PORT_MAP.replace('"Torque_kNm"', '"Torque"'))
    one_clean_error_line(cli("engine", "steady", "--fmu", str(toy_fmu), "--port-map", str(pm_path),
                             "--n-eng", "1500", "--m-inj", "30"), "outputs.tq_brk", "Torque")


def test_port_map_with_unknown_signal(tmp_path):
    from dyncal_gen.errors import UserInputError

    pm_path = tmp_path / "bad.toml"
    pm_path.write_text('[outputs.torque]\nvariable = "Torque_kNm"\n')
    with pytest.raises(UserInputError, match="outputs.torque"):
        PortMap.load(pm_path)
