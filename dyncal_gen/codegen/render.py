# Rendering of the C sources and headers from element designs through the Jinja templates.
"""Turn :class:`~dyncal_gen.codegen.design.Design` objects into C text.

Output is deterministic: no dates, no absolute paths, only the input file
names and their content hashes in the banner, so the same inputs give the same
bytes.
"""

from __future__ import annotations

import jinja2

from templates import environment

from ..signals import SIGNALS
from .fixpt import io_scaling


def _c_lit(v, ctype: str = "int32_t") -> str:
    v = int(v)
    if ctype.startswith("uint"):
        if v < 0:
            raise ValueError(f"negative value {v} for {ctype}")
        return f"{v}u"
    if ctype == "int32_t" and v == -(2**31):
        return "INT32_MIN"
    if ctype == "int64_t":
        return f"INT64_C({v})"
    return str(v)


def _c_rows(values, ctype: str = "int32_t", indent: int = 4, per_line: int = 8) -> str:
    lits = [_c_lit(v, ctype) for v in values]
    lines = []
    for i in range(0, len(lits), per_line):
        chunk = ", ".join(lits[i:i + per_line])
        last = i + per_line >= len(lits)
        lines.append(" " * indent + chunk + ("" if last else ","))
    return "\n".join(lines)


def _env() -> jinja2.Environment:
    env = environment()
    env.filters["c_lit"] = _c_lit
    env.filters["c_i32"] = lambda v: _c_lit(v, "int32_t")
    env.filters["c_i64"] = lambda v: _c_lit(v, "int64_t")
    env.filters["c_rows"] = _c_rows
    return env


def scale_text(frac: int) -> str:
    """``2^-6 (0.015625)``."""
    return f"2^-{frac} ({2.0 ** -frac:.10g})"


def port_docs(signal: str, direction: str, lo: float | None = None, hi: float | None = None) -> dict:
    """Documentation of one raw port for the headers."""
    io = io_scaling(signal)
    sig = SIGNALS[signal]
    rlo, rhi = io.raw_range(sig.minimum if lo is None else lo, sig.maximum if hi is None else hi)
    return {"signal": signal, "direction": direction, "unit": sig.unit,
            "scale_text": scale_text(io.frac), "offset_text": f"{io.offset:g}",
            "raw_lo": rlo, "raw_hi": rhi,
            "description": f"{sig.description} [{sig.unit}], raw = {_raw_formula(io.offset, io.frac)}"}


def _raw_formula(offset: float, frac: int) -> str:
    if offset == 0:
        return f"phys * 2^{frac}"
    sign = "-" if offset > 0 else "+"
    return f"(phys {sign} {abs(offset):g}) * 2^{frac}"


_TITLES = {"polynomial": "recurrent polynomial (Volterra) feedforward controller",
           "lookup": "look-up table",
           "hammerstein_wiener": "Hammerstein-Wiener feedforward controller",
           "pi": "PI controller with anti-windup"}


def render_element(design, banner: str) -> dict[str, str]:
    """``{file name: text}`` for the element's header and source."""
    env = _env()
    el = design.element
    title = f"{_TITLES[design.kind]} for {el.output.signal}"
    ports = [port_docs(p.signal, "in", p.lo, p.hi) for p in el.inputs]
    ports.append(port_docs(el.output.signal, "out", el.output.lo, el.output.hi))
    description = [f"Element '{design.name}' ({design.kind}), period {el.sample_time_s:g} s.",
                   f"Worst-case fixed-point error of {el.output.signal}: "
                   f"{design.report['worst_case_output_error']:.4g} {SIGNALS[el.output.signal].unit} "
                   f"({design.report['worst_case_output_error_percent_of_range']:.3g} % of its range)."]
    common = {"name": design.name, "title": title, "banner": banner, "ports": ports,
              "description": description, "state_fields": design.state_fields,
              "calibration": design.calibration, "convs": design.inputs, "oc": design.output,
              "out_unit": SIGNALS[el.output.signal].unit}
    header = env.get_template("c/controller.h.j2").render(**common)
    source = env.get_template(design.template).render(**common, **design.context)
    return {f"dyncal_{design.name}.h": header, f"dyncal_{design.name}.c": source}


def render_fixpt(banner: str) -> dict[str, str]:
    """The fixed-point support library: ``dyncal_fixpt.h`` and ``dyncal_fixpt.c``."""
    env = _env()
    return {name: env.get_template(f"c/{name}.j2").render(banner=banner)
            for name in ("dyncal_fixpt.h", "dyncal_fixpt.c")}


def render_ecu(set_name: str, designs: dict, input_signals, banner: str) -> dict[str, str]:
    """The ECU-level wrapper over one set: ``dyncal_ecu_init`` / ``dyncal_ecu_step``."""
    env = _env()
    ins = [port_docs(s, "in") for s in input_signals]
    outs = [port_docs(a, "out") for a in designs]
    elems = [{"actuator": a, "name": d.name, "inputs": [c.signal for c in d.inputs]}
             for a, d in designs.items()]
    ctx = {"set_name": set_name, "banner": banner, "ins": ins, "outs": outs, "elements": elems}
    return {f"dyncal_ecu_{set_name}.h": env.get_template("c/ecu.h.j2").render(**ctx),
            f"dyncal_ecu_{set_name}.c": env.get_template("c/ecu.c.j2").render(**ctx)}


def render_verify(designs: list, banner: str) -> str:
    """Test harness: runs many independent lanes of every element over given raw vectors."""
    elems = [{"name": d.name, "inputs": [c.signal for c in d.inputs], "output": d.element.output.signal}
             for d in designs]
    return _env().get_template("c/verify.c.j2").render(banner=banner, elements=elems)
