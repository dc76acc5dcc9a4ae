# Loading and saving controller/map files and ECU set files (which elements make one calibration).
"""Read and write the controller, map and ECU-set JSON files.

An ECU set file names the element commanding each actuator, so the SIL can swap
a dynamic calibration for a static one behind the same ABI::

    {"format": "dyncal.ecu_set", "version": 1, "name": "dynamic",
     "elements": {"m_inj": "m_inj_volterra.json", "soi": "soi_volterra.json",
                  "egr_pos": "egr_pos_volterra.json", "vgt_pos": "vgt_pos_volterra.json"}}

Paths are relative to the set file. Every element's output must be the
actuator it is listed under.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserInputError
from ..fileio import write_json_atomic
from ..signals import ACTUATORS
from . import hammerstein, lookup, pi, polynomial
from .common import FORMAT_TAG, Checker, check_c_name

SET_FORMAT_TAG = "dyncal.ecu_set"
"""Value of the ``format`` field of an ECU set file."""

_PARSERS = {polynomial.KIND: polynomial.parse, lookup.KIND: lookup.parse,
            hammerstein.KIND: hammerstein.parse, pi.KIND: pi.parse}

Element = (polynomial.PolynomialController | lookup.LookupMap
           | hammerstein.HammersteinWienerController | pi.PIController)


def _read_json(path: Path):
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except FileNotFoundError:
        raise UserInputError("file not found", source=str(path)) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise UserInputError(f"not valid JSON ({exc})", source=str(path)) from None


def parse_element(doc, source: str | None = None) -> Element:
    """Validate a controller/map document of any kind."""
    chk = Checker(source)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT_TAG:
        raise chk.fail("format", f"'{FORMAT_TAG}'", doc.get("format") if isinstance(doc, dict) else doc)
    kind = doc.get("kind")
    if kind not in _PARSERS:
        raise chk.fail("kind", f"one of {', '.join(_PARSERS)}", kind)
    return _PARSERS[kind](doc, source)


def load_element(path: str | os.PathLike) -> Element:
    """Load and validate one controller or map file."""
    path = Path(path)
    return parse_element(_read_json(path), str(path))


def save_element(element: Element, path: str | os.PathLike) -> Path:
    """Write an element atomically as key-sorted JSON (same element -> same bytes)."""
    return write_json_atomic(path, element.to_dict())


@dataclass(frozen=True)
class EcuSet:
    """The elements that make one ECU calibration, one per actuator."""

    name: str
    """C-safe set name (e.g. ``dynamic``, ``static_pointwise``)."""
    elements: dict
    """Actuator signal -> element (controller or map)."""
    files: dict
    """Actuator signal -> path of the element file it was loaded from."""

    def reference(self) -> "EcuSetReference":
        """Float64 reference of the whole set (all actuators from one input dict)."""
        return EcuSetReference(self)

    @property
    def input_signals(self) -> tuple[str, ...]:
        """Union of the elements' inputs, operating signals first, in signal-table order."""
        from ..signals import SIGNALS
        used = {p.signal for e in self.elements.values() for p in e.inputs}
        return tuple(s for s in SIGNALS if s in used)


def load_set(path: str | os.PathLike) -> EcuSet:
    """Load a set file and every element it names."""
    path = Path(path)
    doc = _read_json(path)
    chk = Checker(str(path))
    if not isinstance(doc, dict) or doc.get("format") != SET_FORMAT_TAG:
        raise chk.fail("format", f"'{SET_FORMAT_TAG}'", doc.get("format") if isinstance(doc, dict) else doc)
    if doc.get("version") != 1:
        raise chk.fail("version", "1", doc.get("version"))
    name = check_c_name(chk.get(doc, "name", ""), str(path), "name")
    elems = chk.get(doc, "elements", "", kind=dict)
    files = {}
    for act in elems:
        if act not in ACTUATORS:
            raise chk.fail(f"elements.{act}", f"one of the actuators {', '.join(ACTUATORS)}", act)
    for act in ACTUATORS:
        rel = chk.get(elems, act, "elements", kind=str)
        files[act] = (path.parent / rel).resolve()
    return make_set(name, {a: load_element(f) for a, f in files.items()}, files, str(path))


def make_set(name: str, elements: dict, files: dict | None = None, source: str | None = None) -> EcuSet:
    """Build a set, checking each actuator is commanded by exactly the element listed for it."""
    for act in ACTUATORS:
        if act not in elements:
            raise UserInputError(f"no element for actuator '{act}'", source=source, field="elements")
        if elements[act].output.signal != act:
            raise UserInputError(f"element '{elements[act].name}' commands "
                                 f"'{elements[act].output.signal}', not '{act}'",
                                 source=source, field=f"elements.{act}")
    names = [e.name for e in elements.values()]
    if len(set(names)) != len(names):
        raise UserInputError(f"element names must be distinct, got {names}", source=source,
                             field="elements")
    return EcuSet(name, dict(elements), dict(files or {}))


def save_set(ecu_set: EcuSet, path: str | os.PathLike, element_files: dict) -> Path:
    """Write a set file naming ``element_files`` (actuator -> path relative to the set file)."""
    return write_json_atomic(path, {"format": SET_FORMAT_TAG, "version": 1, "name": ecu_set.name,
                                    "elements": {a: str(element_files[a]) for a in ACTUATORS}})


class EcuSetReference:
    """All elements of a set stepped together; ``step`` returns every actuator."""

    def __init__(self, ecu_set: EcuSet):
        self.refs = {a: e.reference() for a, e in ecu_set.elements.items()}

    def init(self) -> None:
        """Reset every element."""
        for r in self.refs.values():
            r.init()

    def step(self, inputs: dict) -> dict:
        """``{signal: phys}`` in, ``{actuator: phys}`` out."""
        out = {}
        for r in self.refs.values():
            out.update(r.step(inputs))
        return out
