# The codegen stage: controllers + maps -> C, A2L, DBC, reports, libraries, verification, manifest.
"""``dyncal codegen`` as a function.

Layout of the output folder::

    c/          dyncal_fixpt.h, dyncal_<element>.h/.c, dyncal_ecu_<set>.h/.c
    verify/     dyncal_verify.c (test harness), libdyncal_verify.so
    lib/        libdyncal_ecu_<set>.so (one per set, same ABI: the SIL loads one)
    a2l/        dyncal_ecu_<set>.a2l (and dyncal_elements.a2l for elements in no set)
    dbc/        dyncal.dbc
    report/     fixed_point.json, fixed_point.md, codegen.json, cppcheck.txt, arm/
    manifest.json

Example
-------
>>> from dyncal_gen.codegen.pipeline import CodegenSettings
>>> CodegenSettings(out="build/ecu").vectors
100000
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..controllers.files import SET_FORMAT_TAG, _read_json, load_set, make_set, parse_element
from ..controllers.common import FORMAT_TAG
from ..errors import UserInputError
from ..fileio import write_json_atomic, write_text_atomic
from ..signals import ACTUATORS, SIGNALS
from . import build, verify
from .a2l import render_a2l
from .dbc import render_dbc
from .design import design_element
from .fixpt import io_scaling
from .names import check_c_name
from .render import render_ecu, render_element, render_fixpt, render_verify


@dataclass
class CodegenSettings:
    """Settings of one code generation run."""

    out: str | Path
    """Output folder."""
    controllers: str | Path | None = None
    """Folder of dynamic controller files (and optionally a set file)."""
    maps: str | Path | None = None
    """Folder of static map files (and optionally a set file)."""
    verify: bool = False
    """Compile and compare C with the bit-exact model and the float reference."""
    trajectory: str | Path | None = None
    """Optional CSV (columns named after signals) run through every element that can use it."""
    vectors: int = 100_000
    """Random raw input vectors per element in the verification (at least 100000 for a full check)."""
    seed: int = 0
    """Seed of the random vectors."""
    arm: bool = True
    """Measure Cortex-M4 sizes when arm-none-eabi-gcc is installed."""
    cppcheck: bool = True
    """Run cppcheck (MISRA addon) when installed."""


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def collect(folder: Path, default_set: str) -> tuple[dict, list, list]:
    """Elements (name -> (element, path)), sets, and skipped files of one folder."""
    if not folder.is_dir():
        raise UserInputError("expected a folder of controller/map JSON files", source=str(folder))
    elements, sets, skipped, set_files = {}, [], [], []
    for path in sorted(folder.glob("*.json")):
        doc = _read_json(path)
        fmt = doc.get("format") if isinstance(doc, dict) else None
        if fmt == FORMAT_TAG:
            el = parse_element(doc, str(path))
            if el.name in elements:
                raise UserInputError(f"element name '{el.name}' also used by {elements[el.name][1].name}",
                                     source=str(path), field="name")
            elements[el.name] = (el, path)
        elif fmt == SET_FORMAT_TAG:
            set_files.append(path)
        else:
            skipped.append(str(path))
    for path in set_files:
        sets.append(load_set(path))
    if not set_files:
        by_act = {}
        for name, (el, path) in elements.items():
            by_act.setdefault(el.output.signal, []).append((el, path))
        if all(len(by_act.get(a, [])) == 1 for a in ACTUATORS):
            sets.append(make_set(default_set, {a: by_act[a][0][0] for a in ACTUATORS},
                                 {a: by_act[a][0][1] for a in ACTUATORS}, str(folder)))
    return elements, sets, skipped


def _markdown_report(designs: list, results: dict) -> str:
    lines = ["# Fixed-point report", "",
             "Worst-case error: bound from interval range analysis (vs the float64 reference, for raw "
             "inputs). Measured: verification vectors (C output vs float reference).", "",
             "| element | output | worst-case bound | % of range | measured max | % of range |",
             "|---|---|---|---|---|---|"]
    for d in designs:
        r = d.report
        m = results.get(d.name, {})
        lines.append(f"| {d.name} | {d.element.output.signal} | {r['worst_case_output_error']:.4g} | "
                     f"{r['worst_case_output_error_percent_of_range']:.3g} | "
                     f"{m.get('max_abs_error', float('nan')):.4g} | "
                     f"{m.get('max_error_percent_of_range', float('nan')):.3g} |")
    for d in designs:
        lines += ["", f"## {d.name}", ""] + [f"- {n}" for n in d.report["notes"]]
        lines += ["", "| quantity | word | frac bits | range | max error | saturation possible |",
                  "|---|---|---|---|---|---|"]
        for row in d.report["intermediates"]:
            lo, hi = row["range"]
            lines.append(f"| {row['name']} | {row['word']} | {row['frac_bits']} | [{lo:.6g}, {hi:.6g}] | "
                         f"{row['max_error']:.3g} | {'yes' if row['saturation_possible'] else 'no'} |")
    return "\n".join(lines) + "\n"


def generate(st: CodegenSettings) -> dict:
    """Run the stage; returns the result object printed by ``--json`` (also written to report/)."""
    out = Path(st.out)
    folders = [(Path(f), name) for f, name in ((st.controllers, "dynamic"), (st.maps, "maps")) if f]
    if not folders:
        raise UserInputError("give --controllers and/or --maps", source="dyncal codegen")
    elements, sets, skipped = {}, [], []
    for folder, default in folders:
        els, ss, sk = collect(folder, default)
        for name in els:
            if name in elements:
                raise UserInputError(f"element name '{name}' appears in two folders", source=str(folder))
        elements.update(els)
        sets += ss
        skipped += sk
    if not elements:
        raise UserInputError("no controller or map files found (format 'dyncal.controller')",
                             source=", ".join(str(f) for f, _ in folders))
    if len({s.name for s in sets}) != len(sets):
        raise UserInputError(f"set names must be distinct, got {[s.name for s in sets]}", source="sets")
    for s in sets:
        check_c_name(s.name, s.name, "name")
    input_hash = {str(p): _sha(p.read_bytes()) for _, p in elements.values()}
    designs = {name: design_element(el) for name, (el, _) in elements.items()}
    files: dict[str, tuple[bytes, list[str]]] = {}

    def put(rel: str, text: str | bytes, made_from: list[str]):
        data = text.encode("utf-8") if isinstance(text, str) else text
        files[rel] = (data, sorted(made_from))

    all_inputs = sorted(input_hash)
    for fname, text in render_fixpt(f"Generated by dyncal {__version__}. Do not edit.").items():
        put(f"c/{fname}", text, [])
    for name, d in designs.items():
        src = str(elements[name][1])
        banner = f"Generated by dyncal {__version__} from {Path(src).name} (sha256 {input_hash[src][:16]}). Do not edit."
        for fname, text in render_element(d, banner).items():
            put(f"c/{fname}", text, [src])
    set_designs = {}
    for s in sets:
        ds = {a: designs[e.name] if e.name in designs else None for a, e in s.elements.items()}
        missing = [e.name for a, e in s.elements.items() if ds[a] is None]
        if missing:
            raise UserInputError(f"set '{s.name}' names elements outside the given folders: {missing}",
                                 source=s.name)
        srcs = [str(elements[d.name][1]) for d in ds.values()]
        banner = f"Generated by dyncal {__version__} for set '{s.name}'. Do not edit."
        for fname, text in render_ecu(s.name, ds, s.input_signals, banner).items():
            put(f"c/{fname}", text, srcs)
        put(f"a2l/dyncal_ecu_{s.name}.a2l",
            render_a2l(f"dyncal_ecu_{s.name}", list(ds.values()),
                       {"in": list(s.input_signals), "out": list(ACTUATORS)}, banner), srcs)
        set_designs[s.name] = ds
    in_sets = {d.name for ds in set_designs.values() for d in ds.values()}
    loose = [d for n, d in designs.items() if n not in in_sets]
    if loose:
        sigs = sorted({c.signal for d in loose for c in d.inputs}, key=list(SIGNALS).index)
        put("a2l/dyncal_elements.a2l",
            render_a2l("dyncal_elements", loose, {"in": sigs, "out": []},
                       f"Generated by dyncal {__version__}. Do not edit."),
            [str(elements[d.name][1]) for d in loose])
    put("dbc/dyncal.dbc", render_dbc(f"Generated by dyncal {__version__}. Do not edit."), [])
    put("verify/dyncal_verify.c", render_verify(list(designs.values()), f"Generated by dyncal {__version__}."),
        all_inputs)
    fp = {"elements": {n: d.report for n, d in designs.items()}}
    put("report/fixed_point.json", json.dumps(fp, indent=2, sort_keys=True) + "\n", all_inputs)
    for rel, (data, _) in files.items():
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / rel, data.decode("utf-8"))
    scan = verify.scan_sources([out / r for r in files if r.startswith("c/")])
    result = {"files": sorted(files), "elements": sorted(designs), "sets": {s.name: {
        a: e.name for a, e in s.elements.items()} for s in sets}, "skipped_files": skipped,
        "compile_flags": list(build.HOST_FLAGS), "source_scan": scan,
        "worst_case_bounds": {n: {"output": d.element.output.signal, "bound_kind": d.report["bound_kind"],
                                  "max_abs_error": d.report["worst_case_output_error"],
                                  "max_error_percent_of_range":
                                      d.report["worst_case_output_error_percent_of_range"]}
                              for n, d in designs.items()}}
    if st.verify:
        result.update(_build_and_verify(st, out, designs, set_designs, sets, files))
    md = _markdown_report(list(designs.values()), result.get("outputs", {}))
    write_text_atomic(out / "report/fixed_point.md", md)
    files["report/fixed_point.md"] = (md.encode(), all_inputs)
    result["files"] = sorted(files)
    write_json_atomic(out / "report/codegen.json", result)
    manifest = {"generator": f"dyncal {__version__}",
                "inputs": [{"path": p, "sha256": h} for p, h in sorted(input_hash.items())],
                "files": []}
    for rel in sorted(files):
        data = (out / rel).read_bytes()
        manifest["files"].append({"path": rel, "sha256": _sha(data), "bytes": len(data),
                                  "made_from": files[rel][1]})
    cg = (out / "report/codegen.json").read_bytes()
    manifest["files"].append({"path": "report/codegen.json", "sha256": _sha(cg), "bytes": len(cg),
                              "made_from": all_inputs})
    write_json_atomic(out / "manifest.json", manifest)
    result["manifest"] = "manifest.json"
    return result


def _build_and_verify(st, out: Path, designs: dict, set_designs: dict, sets: list, files: dict) -> dict:
    """Compile, run the bit-exact comparison, the ECU wrappers, ARM sizes and cppcheck."""
    cdir = out / "c"
    el_srcs = ["dyncal_fixpt.c"] + [f"dyncal_{n}.c" for n in designs]
    # relative file names and cwd = c/: no absolute path ends up in the binaries
    verify_so = out / "verify/libdyncal_verify.so"
    _link(cdir, [*el_srcs, "../verify/dyncal_verify.c"], "verify/libdyncal_verify.so")
    libs = {}
    for name, ds in set_designs.items():
        srcs = ["dyncal_fixpt.c"] + [f"dyncal_{d.name}.c" for d in ds.values()] + [f"dyncal_ecu_{name}.c"]
        libs[name] = _link(cdir, srcs, f"lib/libdyncal_ecu_{name}.so")
    lib = build.VerifyLibrary(verify_so)
    rng = np.random.default_rng(st.seed)
    # many short independent runs: numpy's per-step overhead is paid per step, not per lane,
    # and 200 steps let every recurrence settle (the demo controllers contract within ~20)
    lanes = min(500, max(1, st.vectors))
    steps = max(1, math.ceil(st.vectors / lanes))
    traj = verify.read_trajectory(Path(st.trajectory)) if st.trajectory else None
    outputs, traj_results = {}, {}
    for name, d in designs.items():
        raw = verify.random_inputs(d, steps, lanes, rng)
        outputs[name] = verify.compare_element(d, lib, raw)
        if traj is not None:
            tr = verify.trajectory_inputs(d, traj)
            if tr is not None:
                traj_results[name] = verify.compare_element(d, lib, tr)
    ecu = {}
    for s in sets:
        ds = set_designs[s.name]
        n = 20000
        rows = np.stack([rng.integers(*_raw_span(sig), size=n) for sig in s.input_signals], axis=-1)
        ecu[s.name] = verify.check_ecu_library(out / libs[s.name], ds, s.input_signals, rows, lib)
        if traj is not None and all(sig in traj for sig in s.input_signals):
            trows = np.stack([[io_scaling(sig).raw_of(v) for v in traj[sig]] for sig in s.input_signals], -1)
            ecu[s.name + "_trajectory"] = verify.check_ecu_library(out / libs[s.name], ds, s.input_signals,
                                                                   trows, lib)
    all_res = list(outputs.values()) + list(traj_results.values()) + list(ecu.values())
    res = {"bit_exact": all(r["bit_exact"] for r in all_res),
           "max_lsb_diff": max(r["max_lsb_diff"] for r in all_res),
           "vectors_per_element": steps * lanes, "outputs": outputs, "ecu_wrappers": ecu,
           "libraries": libs, "verify_library": "verify/libdyncal_verify.so"}
    if traj_results:
        res["trajectory"] = traj_results
    for rel in [*libs.values(), "verify/libdyncal_verify.so"]:
        files[rel] = ((out / rel).read_bytes(), sorted(str(p) for p in files.get(rel, (b"", []))[1]))
    if st.arm and build.arm_available():
        lib_src = [cdir / "dyncal_fixpt.c"]
        groups = {n: lib_src + [cdir / f"dyncal_{d.name}.c" for d in ds.values()] + [cdir / f"dyncal_ecu_{n}.c"]
                  for n, ds in set_designs.items()}
        groups["all_elements"] = lib_src + [cdir / f"dyncal_{n}.c" for n in designs]
        res["arm_cortex_m4"] = {n: build.arm_measure(srcs, cdir, out / "report/arm" / n)
                                for n, srcs in groups.items()}
    else:
        res["arm_cortex_m4"] = None
    if st.cppcheck and build.cppcheck_available():
        # one run per ECU image: two sets define the same dyncal_ecu_* functions by design
        groups = {n: ["dyncal_fixpt.c", *[f"dyncal_{d.name}.c" for d in ds.values()], f"dyncal_ecu_{n}.c"]
                  for n, ds in set_designs.items()}
        in_sets = {d.name for ds in set_designs.values() for d in ds.values()}
        loose = [f"dyncal_{n}.c" for n in designs if n not in in_sets]
        if loose:
            groups["elements"] = ["dyncal_fixpt.c", *loose]
        res["cppcheck"] = {}
        for g, srcs in groups.items():
            rel = f"report/cppcheck_{g}.txt"
            res["cppcheck"][g] = build.run_cppcheck([cdir / f for f in srcs], cdir, out / rel)
            files[rel] = (b"", [])
    else:
        res["cppcheck"] = None
    return res


def _link(cdir: Path, sources: list[str], rel: str) -> str:
    """Build shared library ``rel`` (relative to the output folder) from sources in ``cdir``.

    gcc runs inside ``cdir`` on relative names (no absolute path ends up in the binary) and
    writes a temporary file that is renamed into place, so a killed run leaves no half library.
    """
    target = cdir.parent / rel
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp")
    build._run(["gcc", *build.HOST_FLAGS, "-O2", "-fPIC", "-shared", "-I.", *sources,
                "-o", os.path.relpath(tmp, cdir)], cwd=cdir)
    os.replace(tmp, target)
    return rel


def _raw_span(signal: str) -> tuple[int, int]:
    io = io_scaling(signal)
    return 0, io.raw_max + 1
