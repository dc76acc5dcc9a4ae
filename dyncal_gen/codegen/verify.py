# Verification of generated C: C vs bit-exact model, fixed vs float error, and source scans.
"""Checks that the compiled controllers do exactly what the model says.

* :func:`random_inputs`: seeded raw vectors, mostly inside the declared ranges,
  with the range ends, zero and the raw maximum mixed in, and some arbitrary
  uint16 values (out-of-range raw must be clipped, not misbehave);
* :func:`compare_element`: runs C (through the verify library) and the
  bit-exact model on the same vectors (must match exactly), and the float64
  reference on the physical values of the same raw inputs;
* :func:`scan_sources`: no floating-point types, no dynamic memory, and no
  recursion (call graph of the generated functions has no cycle).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from ..signals import SIGNALS
from .fixpt import io_scaling


def random_inputs(design, steps: int, lanes: int, rng: np.random.Generator) -> np.ndarray:
    """Raw inputs of shape (steps, lanes, n_inputs) for one element."""
    cols = []
    for conv in design.inputs:
        io = conv.io
        x = rng.integers(conv.raw_lo, conv.raw_hi + 1, size=(steps, lanes))
        pick = rng.random((steps, lanes))
        edges = np.array([conv.raw_lo, conv.raw_hi, 0, io.raw_max])
        x = np.where(pick < 0.08, edges[rng.integers(0, 4, size=(steps, lanes))], x)
        x = np.where(pick > 0.97, rng.integers(0, 65536, size=(steps, lanes)), x)
        # hold some lanes still for a while so recurrent controllers also settle
        if steps > 10:
            held = rng.random(lanes) < 0.25
            x[:, held] = np.repeat(x[::50, held], 50, axis=0)[:steps]
        cols.append(x)
    return np.stack(cols, axis=-1).astype(np.uint16)


def run_model(design, raw_in: np.ndarray, observed: dict | None = None) -> np.ndarray:
    """Bit-exact model over (steps, lanes, n_inputs) raw inputs.

    If ``observed`` is given it receives, per intermediate the model watches, the
    range seen (real units) next to the range the analysis predicted.
    """
    m = design.model()
    m.init()
    sigs = [c.signal for c in design.inputs]
    out = np.empty(raw_in.shape[:2], dtype=np.int64)
    for k in range(raw_in.shape[0]):
        out[k] = m.step({s: raw_in[k, :, i].astype(np.int64) for i, s in enumerate(sigs)})
    if observed is not None:
        rows = {r["name"]: r for r in design.report["intermediates"]}
        for name, (lo, hi) in m.observer.ranges.items():
            row = rows[name]
            lsb = 2.0 ** -row["frac_bits"]
            seen = [lo * lsb, hi * lsb]
            # the integer holds the real value plus at most its error bound
            tol = row["max_error"] + lsb
            observed[name] = {"seen": seen, "analysed": row["range"], "tolerance": tol,
                              "inside": bool(seen[0] >= row["range"][0] - tol and seen[1] <= row["range"][1] + tol)}
    return out


def run_float(design, raw_in: np.ndarray) -> np.ndarray:
    """Float64 reference over the physical values of the raw inputs."""
    ref = design.element.reference()
    ref.init()
    sigs = [c.signal for c in design.inputs]
    out = np.empty(raw_in.shape[:2], dtype=np.float64)
    for k in range(raw_in.shape[0]):
        res = ref.step({s: io_scaling(s).phys_of(raw_in[k, :, i].astype(np.float64))
                        for i, s in enumerate(sigs)})
        out[k] = res[design.element.output.signal]
    return out


def compare_element(design, lib, raw_in: np.ndarray) -> dict:
    """C vs model (LSB difference) and fixed vs float (physical error) on ``raw_in``."""
    c_out = lib.run(design.name, raw_in).astype(np.int64)
    observed: dict = {}
    m_out = run_model(design, raw_in, observed)
    f_out = run_float(design, raw_in)
    out = design.element.output
    io = io_scaling(out.signal)
    err = np.abs(io.phys_of(c_out.astype(np.float64)) - f_out)
    span = out.hi - out.lo
    return {"vectors": int(c_out.size), "max_lsb_diff": int(np.max(np.abs(c_out - m_out))),
            "bit_exact": bool(np.array_equal(c_out, m_out)), "output": out.signal,
            "max_abs_error": float(np.max(err)), "max_error_percent_of_range": float(100 * np.max(err) / span),
            "rms_error": float(np.sqrt(np.mean(err**2))), "observed_ranges": observed,
            "observed_inside_analysed": all(o["inside"] for o in observed.values())}


def read_trajectory(path: Path) -> dict:
    """A CSV with a header of canonical signal names (extra columns are ignored)."""
    try:
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=np.float64, encoding="utf-8")
    except FileNotFoundError:
        raise UserInputError("file not found", source=str(path)) from None
    except ValueError as exc:
        raise UserInputError(f"not a numeric CSV with a header row ({exc})", source=str(path)) from None
    if data.dtype.names is None or data.size < 2:
        raise UserInputError("expected a header row of signal names and at least 2 rows", source=str(path))
    cols = {n: np.atleast_1d(data[n]) for n in data.dtype.names if n in SIGNALS}
    if not cols:
        raise UserInputError(f"no column named after a signal ({', '.join(SIGNALS)})", source=str(path))
    for n, v in cols.items():
        if not np.all(np.isfinite(v)):
            raise UserInputError("expected finite numbers in every row", source=str(path), field=n)
    return cols


def trajectory_inputs(design, traj: dict) -> np.ndarray | None:
    """Raw inputs (steps, 1, n_inputs) of a trajectory, or None if it lacks one of the inputs."""
    sigs = [c.signal for c in design.inputs]
    if not all(s in traj for s in sigs):
        return None
    cols = [np.array([io_scaling(s).raw_of(v) for v in traj[s]], dtype=np.int64) for s in sigs]
    return np.stack(cols, axis=-1)[:, None, :].astype(np.uint16)


def check_ecu_library(path: Path, designs: dict, input_signals, raw_rows: np.ndarray, elements) -> dict:
    """Step the ECU wrapper through ctypes and compare every actuator with its element.

    ``raw_rows`` has shape (steps, n_inputs) in the order of ``input_signals``;
    ``elements`` is the :class:`~dyncal_gen.codegen.build.VerifyLibrary` whose
    element code :func:`compare_element` has proven equal to the bit-exact models,
    so equality here proves the wrapper's wiring and state handling.
    """
    from .ecu_lib import EcuLibrary
    ecu = EcuLibrary(path)
    if ecu.inputs != tuple(input_signals) or set(ecu.outputs) != set(designs):
        return {"steps": 0, "max_lsb_diff": -1, "bit_exact": False,
                "problem": f"library signals {ecu.inputs} -> {ecu.outputs} differ from the set"}
    got = np.zeros((len(raw_rows), len(designs)), dtype=np.int64)
    for k, row in enumerate(raw_rows):
        y = ecu.step_raw(dict(zip(input_signals, row)))
        got[k] = [y[a] for a in designs]
    worst = 0
    for j, d in enumerate(designs.values()):
        cols = [list(input_signals).index(c.signal) for c in d.inputs]
        want = elements.run(d.name, raw_rows[:, None, cols]).astype(np.int64)[:, 0]
        worst = max(worst, int(np.max(np.abs(got[:, j] - want))))
    return {"steps": int(len(raw_rows)), "max_lsb_diff": worst, "bit_exact": worst == 0,
            "state_bytes": len(ecu.state)}


_FORBIDDEN = {"floating-point type": re.compile(r"\b(float|double)\b"),
              "dynamic memory": re.compile(r"\b(malloc|calloc|realloc|free)\s*\(")}
_FUNC_DEF = re.compile(r"^[A-Za-z_][\w \*]*?\b([A-Za-z_]\w*)\s*\([^;{]*\)\s*\n\{", re.M)
_CALL = re.compile(r"\b([A-Za-z_]\w*)\s*\(")


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


def scan_sources(paths: list[Path]) -> dict:
    """Forbidden constructs and recursion in generated C text (comments ignored)."""
    findings = []
    bodies: dict[str, str] = {}
    for p in paths:
        text = _strip_comments(p.read_text())
        for what, rx in _FORBIDDEN.items():
            for m in rx.finditer(text):
                findings.append(f"{p.name}: {what} '{m.group(0).strip()}'")
        for m in _FUNC_DEF.finditer(text):
            start = m.end()
            end = text.find("\n}", start)
            bodies[m.group(1)] = text[start:end]
    graph = {f: {c for c in _CALL.findall(b) if c in bodies} for f, b in bodies.items()}
    cycles = []
    for root in graph:   # iterative DFS from each function: is root reachable from itself?
        stack, seen = list(graph[root]), set()
        while stack:
            f = stack.pop()
            if f == root:
                cycles.append(root)
                break
            if f not in seen:
                seen.add(f)
                stack.extend(graph[f])
    return {"forbidden": findings, "recursive_functions": sorted(cycles), "functions": len(bodies),
            "clean": not findings and not cycles}
