# Code generation compiled and run for real: bit-exactness, error budget, sanitizers, sizes, scans.
from __future__ import annotations

import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from dyncal_gen.codegen import build
from dyncal_gen.codegen.pipeline import CodegenSettings, generate
from dyncal_gen.controllers import Port, examples as ex, save_element, save_set
from dyncal_gen.errors import UserInputError
from dyncal_gen.controllers.hammerstein import HammersteinWienerController, InputNonlinearity, LinearBlock
from dyncal_gen.controllers.polynomial import PolynomialController, Regressor, Term


def write_folder(folder, elements):
    folder.mkdir(parents=True, exist_ok=True)
    for e in elements:
        save_element(e, folder / f"{e.name}.json")
    return folder


@pytest.fixture(scope="session")
def demo_inputs(tmp_path_factory):
    """The demo dynamic set, the demo map set and a drive-cycle-like trajectory CSV."""
    root = tmp_path_factory.mktemp("codegen_in")
    ctl = write_folder(root / "controllers", ex.demo_dynamic_set().elements.values())
    maps = write_folder(root / "maps", ex.demo_static_set().elements.values())
    from dyncal_gen.cycles.catalogue import operating_trajectory
    eudc = operating_trajectory("eudc")            # 400 s at 10 Hz, the shipped C-segment car
    traj = root / "eudc.csv"
    np.savetxt(traj, np.column_stack([eudc.time_s, eudc.n_eng, eudc.tq_dem]), delimiter=",",
               header="t,n_eng,tq_dem", comments="")
    t = ex.demo_trajectory(2000, seed=3)          # wider speed / torque span than the EUDC
    short = root / "short.csv"
    np.savetxt(short, np.column_stack([t["t"], t["n_eng"], t["tq_dem"]])[:200], delimiter=",",
               header="t,n_eng,tq_dem", comments="")
    return ctl, maps, traj, short


@pytest.fixture(scope="session")
def full_run(demo_inputs, tmp_path_factory):
    """One complete verified run (100000 random vectors per element, trajectory, ARM, cppcheck)."""
    ctl, maps, traj, _ = demo_inputs
    out = tmp_path_factory.mktemp("codegen_out") / "ecu"
    res = generate(CodegenSettings(out=out, controllers=ctl, maps=maps, verify=True, trajectory=traj))
    return out, res


def test_c_equals_bit_exact_model_on_100000_vectors_per_element(full_run):
    _, res = full_run
    assert res["bit_exact"] is True and res["max_lsb_diff"] == 0
    assert res["vectors_per_element"] >= 100_000
    assert len(res["outputs"]) == 8
    for name, o in res["outputs"].items():
        assert o["bit_exact"], name
        assert o["vectors"] >= 100_000
        # simulation check: every watched intermediate stayed inside its analysed range
        assert o["observed_inside_analysed"], (name, o["observed_ranges"])
    for name, w in res["ecu_wrappers"].items():
        assert w["bit_exact"], name


def test_fixed_vs_float_error_within_half_percent_over_the_eudc(full_run):
    _, res = full_run
    assert set(res["trajectory"]) == set(res["outputs"])
    for name, o in res["trajectory"].items():
        assert o["vectors"] == 4001
        assert o["bit_exact"]
        assert o["max_error_percent_of_range"] <= 0.5, (name, o)
        assert o["max_abs_error"] > 0.0          # quantisation is real, not a float in disguise


def test_worst_case_bound_covers_the_measured_error(full_run):
    _, res = full_run
    for name, o in res["outputs"].items():
        b = res["worst_case_bounds"][name]
        assert b["bound_kind"] == "all_steps", name     # the demo recurrences all contract errors
        assert o["max_abs_error"] <= b["max_abs_error"] * (1 + 1e-9), (name, o["max_abs_error"], b)


def test_range_analysis_proves_no_saturation_for_in_range_inputs(full_run):
    out, _ = full_run
    rep = json.loads((out / "report/fixed_point.json").read_text())
    for name, r in rep["elements"].items():
        assert r["all_saturation_proven_impossible"], name
        assert r["intermediates"], name
    md = (out / "report/fixed_point.md").read_text()
    assert "| m_inj_volterra | m_inj |" in md


def test_generated_code_has_no_float_no_malloc_no_recursion(full_run, tmp_path):
    out, res = full_run
    assert res["source_scan"]["clean"] and res["source_scan"]["functions"] > 20
    text = "\n".join(p.read_text() for p in (out / "c").glob("*.[ch]"))
    assert not re.search(r"\b(float|double|malloc|calloc|free)\b", text)
    # host objects: nothing undefined (no libm, no float helpers), no scalar floating-point instruction
    objs = []
    for src in sorted((out / "c").glob("*.c")):
        obj = tmp_path / (src.stem + ".o")
        subprocess.run(["gcc", *build.HOST_FLAGS, "-O2", f"-I{out / 'c'}", "-c", str(src), "-o", str(obj)],
                       check=True)
        objs.append(str(obj))
    nm = subprocess.run(["nm", "-u", *objs], capture_output=True, text=True, check=True).stdout
    undefined = {ln.split()[-1] for ln in nm.splitlines() if ln.strip().startswith("U")}
    defined = subprocess.run(["nm", "--defined-only", *objs], capture_output=True, text=True).stdout
    assert undefined <= {ln.split()[-1] for ln in defined.splitlines() if len(ln.split()) == 3}
    dis = subprocess.run(["objdump", "-d", *objs], capture_output=True, text=True, check=True).stdout
    assert not re.search(r"\b(add|sub|mul|div|sqrt)s[sd]\b|\bcvt(t?s[sd]2si|si2s[sd])\b|\bu?comis[sd]\b", dis)


def test_ubsan_and_asan_clean_on_random_raw_vectors(full_run, tmp_path):
    out, _ = full_run
    cdir = out / "c"
    srcs = [str(p) for p in sorted(cdir.glob("*.c")) if not p.name.startswith("dyncal_ecu_")]
    exe = tmp_path / "verify_san"
    subprocess.run(["gcc", *build.HOST_FLAGS, *build.SANITIZE_FLAGS, "-DDYNCAL_VERIFY_MAIN", f"-I{cdir}",
                    *srcs, str(out / "verify/dyncal_verify.c"), "-o", str(exe)], check=True)
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "runtime error" not in run.stderr and "AddressSanitizer" not in run.stderr
    assert run.stdout.startswith("checksum ")


ECU_DRIVER = r"""
#include <stdio.h>
#include "dyncal_ecu_SET.h"
int main(void)
{
    dyncal_ecu_state_t s;
    dyncal_ecu_in_t in;
    dyncal_ecu_out_t out;
    uint32_t x = 7u;
    unsigned long sum = 0ul;
    dyncal_ecu_init(&s);
    for (uint32_t k = 0u; k < 50000u; k++) {
        x = x * 1103515245u + 12345u;
        in.n_eng = (uint16_t)(x >> 16);
        x = x * 1103515245u + 12345u;
        in.tq_dem = (uint16_t)(x >> 16);
        dyncal_ecu_step(&s, &in, &out);
        sum += (unsigned long)out.m_inj + out.soi + out.egr_pos + out.vgt_pos;
    }
    printf("%lu\n", sum);
    return 0;
}
"""


def test_ecu_wrappers_ubsan_and_asan_clean(full_run, tmp_path):
    out, res = full_run
    cdir = out / "c"
    for set_name, elements in res["sets"].items():
        main = tmp_path / f"main_{set_name}.c"
        main.write_text(ECU_DRIVER.replace("SET", set_name))
        srcs = [cdir / "dyncal_fixpt.c", cdir / f"dyncal_ecu_{set_name}.c",
                *[cdir / f"dyncal_{e}.c" for e in elements.values()]]
        exe = tmp_path / f"ecu_{set_name}"
        subprocess.run(["gcc", *build.HOST_FLAGS, *build.SANITIZE_FLAGS, f"-I{cdir}", *map(str, srcs), str(main),
                        "-o", str(exe)], check=True)
        run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0 and "runtime error" not in run.stderr, run.stderr
        assert int(run.stdout) > 0


def test_dbc_scalings_agree_with_the_c_interface(full_run):
    cantools = pytest.importorskip("cantools")
    out, _ = full_run
    db = cantools.database.load_file(str(out / "dbc/dyncal.dbc"))
    for m in db.messages:
        assert m.length == 8 and m.frame_id < 0x800 and not m.is_extended_frame
    header = (out / "c/dyncal_ecu_dynamic.h").read_text()
    for sig in ("n_eng", "tq_dem", "m_inj", "soi", "egr_pos", "vgt_pos"):
        msg = db.get_message_by_name("DRIVER_DEMAND" if sig in ("n_eng", "tq_dem") else "ECU_COMMAND")
        s = msg.get_signal_by_name(sig)
        # the header documents phys = raw * 2^-f + offset: same numbers as the DBC
        m = re.search(rf"\*\s+{sig}\s+\w+\s+scale 2\^-(\d+) \(([\d.e-]+)\) \S+, offset (\S+)", header)
        assert m, sig
        assert s.scale == 2.0 ** -int(m.group(1)) and s.offset == float(m.group(3))
    cmd = db.get_message_by_name("ECU_COMMAND")
    names = [s.name for s in cmd.signals]
    assert names[-2:] == ["alive_counter", "crc"] and cmd.get_signal_by_name("crc").length == 8


def test_e2e_protection_matches_the_dbc_layout(full_run):
    cantools = pytest.importorskip("cantools")
    from dyncal_gen.codegen.dbc import crc8_sae_j1850, e2e_check, e2e_protect
    out, _ = full_run
    cmd = cantools.database.load_file(str(out / "dbc/dyncal.dbc")).get_message_by_name("ECU_COMMAND")
    raw = cmd.encode({"m_inj": 31.25, "soi": -6.0, "egr_pos": 40.0, "vgt_pos": 75.0,
                      "alive_counter": 0, "crc": 0})
    frame = e2e_protect(raw, 9)
    dec = cmd.decode(frame)
    assert dec["alive_counter"] == 9 and dec["crc"] == crc8_sae_j1850(frame[:7])
    assert dec["m_inj"] == 31.25 and dec["vgt_pos"] == 75.0      # the payload is untouched
    assert e2e_check(frame) and not e2e_check(bytes([frame[0] ^ 1]) + frame[1:])
    assert crc8_sae_j1850(b"123456789") == 0x4B                  # the standard check value


def test_ecu_library_through_can_encoding_matches_float_reference(full_run):
    """Physical demand -> DBC-encoded frame -> raw -> ECU .so -> raw command -> DBC decode."""
    cantools = pytest.importorskip("cantools")
    import ctypes
    out, res = full_run
    db = cantools.database.load_file(str(out / "dbc/dyncal.dbc"))
    lib = ctypes.CDLL(str(out / res["libraries"]["maps"]))

    class In(ctypes.Structure):
        _fields_ = [("n_eng", ctypes.c_uint16), ("tq_dem", ctypes.c_uint16)]

    class Out(ctypes.Structure):
        _fields_ = [(a, ctypes.c_uint16) for a in ("m_inj", "soi", "egr_pos", "vgt_pos")]

    lib.dyncal_ecu_state_size.restype = ctypes.c_uint32
    state = ctypes.create_string_buffer(lib.dyncal_ecu_state_size())
    lib.dyncal_ecu_init(state)
    ref = ex.demo_static_set().reference()
    drv, cmd = db.get_message_by_name("DRIVER_DEMAND"), db.get_message_by_name("ECU_COMMAND")
    for n, tq in [(850.0, 20.0), (1800.0, 150.0), (3300.0, 410.0), (2222.0, -40.0)]:
        frame = drv.encode({"n_eng": n, "tq_dem": tq, "alive_counter": 0, "crc": 0})
        raw = drv.decode(frame, decode_choices=False, scaling=False)
        x, y = In(raw["n_eng"], raw["tq_dem"]), Out()
        lib.dyncal_ecu_step(state, ctypes.byref(x), ctypes.byref(y))
        phys = cmd.decode(cmd.encode({**{a: getattr(y, a) for a in ("m_inj", "soi", "egr_pos", "vgt_pos")},
                                      "alive_counter": 1, "crc": 0}, scaling=False))
        want = ref.step({"n_eng": n, "tq_dem": tq})
        for a in ("m_inj", "soi", "egr_pos", "vgt_pos"):
            span = {"m_inj": 80, "soi": 40, "egr_pos": 100, "vgt_pos": 80}[a]
            # the DBC quantises the demand (<= half an LSB) before the map sees it
            assert abs(phys[a] - float(want[a])) <= 0.002 * span, (a, n, tq)


def test_a2l_parses_and_its_scalings_agree_with_c_and_maps(full_run):
    out, _ = full_run
    a2l_path = out / "a2l/dyncal_ecu_maps.a2l"
    try:
        import pya2l
        from pya2l import model
    except ImportError:       # pragma: no cover - pya2ldb installs from PyPI on the project machines
        pytest.skip("pya2ldb not installed")
    session = pya2l.import_a2l(str(a2l_path), in_memory=True, progress_bar=False, loglevel="ERROR")
    compu = {c.name: (c.coeffs_linear.a, c.coeffs_linear.b) for c in session.query(model.CompuMethod).all()}
    from dyncal_gen.codegen.fixpt import io_scaling
    for sig in ("n_eng", "tq_dem", "m_inj", "soi", "egr_pos", "vgt_pos"):
        io = io_scaling(sig)
        assert compu[f"CM_{sig}"] == (io.scale, io.offset)
    chars = {c.name: c for c in session.query(model.Characteristic).all()}
    soi = chars["dyncal_soi_map_values"]
    assert soi.type == "MAP" and soi.conversion == "CM_soi"
    # the stored C table, read through the A2L conversion, is the JSON map to half an LSB
    src = (out / "c/dyncal_soi_map.c").read_text()
    body = src.split("dyncal_soi_map_values[16][16] = {", 1)[1].split("};", 1)[0]
    stored = np.array([int(v) for v in re.findall(r"(\d+)u", body)]).reshape(16, 16)
    a, b = compu["CM_soi"]
    assert np.max(np.abs(stored * a + b - ex.demo_map("soi").values)) <= 0.5 * a + 1e-12
    measurements = {m.name for m in session.query(model.Measurement).all()}
    assert {"n_eng", "tq_dem", "m_inj_cmd", "vgt_pos_cmd"} <= measurements
    axes = {p.name for p in session.query(model.AxisPts).all()}
    assert "dyncal_soi_map_bp_n_eng" in axes
    # controller constants: stored integer * COMPU factor = the coefficient of the JSON file
    dyn = pya2l.import_a2l(str(out / "a2l/dyncal_ecu_dynamic.a2l"), in_memory=True, progress_bar=False,
                           loglevel="ERROR")
    dcompu = {c.name: c.coeffs_linear.a for c in dyn.query(model.CompuMethod).all()}
    dchars = {c.name: c for c in dyn.query(model.Characteristic).all()}
    csrc = (out / "c/dyncal_m_inj_volterra.c").read_text()
    for k, term in enumerate(ex.demo_volterra("m_inj").terms):
        sym = f"dyncal_m_inj_volterra_k{k}"
        stored = int(re.search(rf"const int(?:16|32)_t {sym} = (-?\d+);", csrc).group(1))
        factor = dcompu[dchars[sym].conversion]
        assert abs(stored * factor - term.coefficient) <= factor, sym
    assert dchars["dyncal_vgt_pos_hw_w0"].type == "VAL_BLK"


def test_manifest_lists_every_file_with_its_hash(full_run):
    import hashlib
    out, res = full_run
    man = json.loads((out / "manifest.json").read_text())
    listed = {f["path"]: f for f in man["files"]}
    assert set(res["files"]) <= set(listed)
    for path, f in listed.items():
        assert hashlib.sha256((out / path).read_bytes()).hexdigest() == f["sha256"], path
    assert len(man["inputs"]) == 8 and all(len(i["sha256"]) == 64 for i in man["inputs"])
    assert listed["c/dyncal_soi_map.c"]["made_from"][0].endswith("soi_map.json")


def test_cortex_m4_sizes_and_no_soft_float(full_run):
    if not build.arm_available():
        pytest.skip("arm-none-eabi-gcc not installed")
    _, res = full_run
    arm = res["arm_cortex_m4"]
    for name, a in arm.items():
        assert a["soft_float_symbols"] == [], name
    both = arm["all_elements"]
    assert both["text_bytes"] + both["rodata_bytes"] < 8 * 1024
    dyn = arm["dynamic"]
    assert dyn["ram_bytes"] + res["ecu_wrappers"]["dynamic"]["state_bytes"] < 256


def test_cppcheck_report_is_kept(full_run):
    if not build.cppcheck_available():
        pytest.skip("cppcheck not installed")
    out, res = full_run
    assert set(res["cppcheck"]) == {"dynamic", "maps"}
    for group, r in res["cppcheck"].items():
        assert (out / "report" / r["report"]).exists()
        assert r["errors"] == 0 and r["warnings"] == 0, (group, r)


def test_same_inputs_give_same_bytes(demo_inputs, tmp_path):
    ctl, maps, _, _ = demo_inputs
    kw = dict(controllers=ctl, maps=maps, verify=True, vectors=200, arm=False, cppcheck=False)
    a = generate(CodegenSettings(out=tmp_path / "a", **kw))
    b = generate(CodegenSettings(out=tmp_path / "b", **kw))
    assert "lib/libdyncal_ecu_dynamic.so" in a["files"]      # binaries too: no paths or dates inside
    assert a["files"] == b["files"]
    for rel in a["files"]:
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes(), rel
    assert (tmp_path / "a/manifest.json").read_bytes() == (tmp_path / "b/manifest.json").read_bytes()


def test_generalised_polynomial_hw_and_pi_are_bit_exact(tmp_path):
    """Lag-0 and lag-2 regressors, a cubic term, an HW input without sigmoid units, a PI loop."""
    tq, n = Port.make("tq_dem", -50.0, 450.0), Port.make("n_eng", 600.0, 4500.0)
    regs = (Regressor("tq_dem", 0), Regressor("tq_dem", 2), Regressor("n_eng", 1), Regressor("soi", 1),
            Regressor("soi", 2))
    terms = (Term(-0.1, (0, 0, 0, 0, 0)), Term(0.3, (1, 0, 0, 0, 0)), Term(0.1, (0, 1, 0, 0, 0)),
             Term(-0.4, (0, 0, 1, 0, 0)), Term(0.5, (0, 0, 0, 1, 0)), Term(-0.2, (0, 0, 0, 0, 1)),
             Term(0.05, (2, 0, 1, 0, 0)), Term(-0.03, (0, 1, 0, 1, 0)))
    poly = PolynomialController("soi_poly3", (tq, n), Port.make("soi"), regs, terms, initial_output=-5.0)
    hw = HammersteinWienerController(
        "egr_hw_small", (tq, n), Port.make("egr_pos"),
        (InputNonlinearity((2.0, -3.0), (0.5, 0.1), (0.3, -0.2), 0.1, 0.05),
         InputNonlinearity((), (), (), -0.5, 0.0)),
        (LinearBlock((0.4,), (), 0), LinearBlock((0.1, 0.2, 0.05), (-0.6, 0.08), 2)),
        (-1.5, -0.5, 0.0, 0.7, 1.5), (-1.0, -0.6, 0.0, 0.5, 1.0))
    folder = write_folder(tmp_path / "ctl", [poly, hw, ex.demo_pi_boost(), ex.demo_torque_curve(),
                                             ex.demo_map("soi", even_torque=False)])
    res = generate(CodegenSettings(out=tmp_path / "out", controllers=folder, verify=True, vectors=20_000,
                                   arm=False, cppcheck=False))
    assert res["bit_exact"] and res["max_lsb_diff"] == 0
    assert res["sets"] == {}               # not one element per actuator: no ECU wrapper
    assert "a2l/dyncal_elements.a2l" in res["files"]
    for name, o in res["outputs"].items():
        assert o["bit_exact"], name
        assert o["max_error_percent_of_range"] <= 0.5, (name, o)
        assert o["observed_inside_analysed"], (name, o["observed_ranges"])


def test_cli_prints_the_contract_fields(cli, demo_inputs, tmp_path):
    ctl, maps, _, short = demo_inputs
    proc = cli("codegen", "--controllers", str(ctl), "--maps", str(maps), "-o", str(tmp_path / "ecu"),
               "--verify", "--vectors", "1000", "--trajectory", str(short), "--no-arm", "--no-cppcheck", "--json")
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    for key in ("files", "bit_exact", "max_lsb_diff", "outputs", "compile_flags"):
        assert key in res
    assert "-Wsign-conversion" in res["compile_flags"]
    o = res["outputs"]["m_inj_volterra"]
    assert {"max_abs_error", "max_error_percent_of_range"} <= set(o)
    assert (tmp_path / "ecu/lib/libdyncal_ecu_dynamic.so").exists()


@pytest.mark.parametrize("name", ["double", "x;y", "m_inj\n#include <stdlib.h>", "_reserved", "9lives",
                                  "a" * 41, "m\u00e4p"])
def test_unsafe_names_are_refused(tmp_path, name):
    doc = ex.demo_map("soi").to_dict()
    doc["name"] = name
    folder = tmp_path / "maps"
    folder.mkdir()
    (folder / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(UserInputError) as info:
        generate(CodegenSettings(out=tmp_path / "out", maps=folder))
    assert info.value.field == "name" and info.value.source.endswith("bad.json")
    assert not (tmp_path / "out").exists()


def test_unsafe_set_name_is_refused(tmp_path):
    s = ex.demo_static_set()
    folder = write_folder(tmp_path / "maps", s.elements.values())
    save_set(s, folder / "set.json", {a: f"{e.name}.json" for a, e in s.elements.items()})
    doc = json.loads((folder / "set.json").read_text())
    doc["name"] = "static"
    (folder / "set.json").write_text(json.dumps(doc))
    with pytest.raises(UserInputError, match="reserved word"):
        generate(CodegenSettings(out=tmp_path / "out", maps=folder))


def test_cli_bad_input_exits_2_with_one_line(cli, demo_inputs, tmp_path):
    doc = ex.demo_map("soi").to_dict()
    doc["name"] = "int"
    folder = tmp_path / "maps"
    folder.mkdir()
    (folder / "bad.json").write_text(json.dumps(doc))
    proc = cli("codegen", "--maps", str(folder), "-o", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert "bad.json" in proc.stderr and "field 'name'" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    proc = cli("codegen", "--controllers", str(tmp_path / "nowhere"), "-o", str(tmp_path / "o"))
    assert proc.returncode == 2 and "expected a folder" in proc.stderr


def test_bad_trajectory_is_a_user_error(demo_inputs, tmp_path):
    ctl = demo_inputs[0]
    bad = tmp_path / "bad.csv"
    bad.write_text("speed,torque\n1,2\n3,4\n")
    with pytest.raises(UserInputError, match="no column named after a signal"):
        generate(CodegenSettings(out=tmp_path / "o2", controllers=ctl, verify=True, vectors=100,
                                 trajectory=bad, arm=False, cppcheck=False))


def test_ecu_library_loader_matches_float_reference_in_physical_units(full_run):
    from dyncal_gen.codegen.ecu_lib import EcuLibrary
    out, res = full_run
    ecu = EcuLibrary(out / res["libraries"]["dynamic"])
    assert ecu.set_name == "dynamic" and ecu.inputs == ("n_eng", "tq_dem")
    assert ecu.outputs == ("m_inj", "soi", "egr_pos", "vgt_pos")
    ref = ex.demo_dynamic_set().reference()
    ref.init()
    t = ex.demo_trajectory(300, seed=5)
    for n, tq in zip(t["n_eng"], t["tq_dem"]):
        from dyncal_gen.codegen.fixpt import io_scaling
        # feed the float reference the same (raw-rounded) demand the ECU sees
        q = {s: io_scaling(s).phys_of(io_scaling(s).raw_of(v)) for s, v in (("n_eng", n), ("tq_dem", tq))}
        got, want = ecu.step(q), ref.step(q)
        for a in ecu.outputs:
            assert abs(got[a] - float(want[a])) <= 0.02, (a, got[a], float(want[a]))


def test_tools_are_reported_absent_cleanly(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda _: None)
    assert build.arm_available() is False and build.cppcheck_available() is False
