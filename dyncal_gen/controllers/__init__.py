# Controller and map file formats (written by invert/static, read by codegen) and float references.
"""Feedforward controllers, PI loops and static maps: formats and float64 references.

Every element has ``reference()`` returning an object with ``init()`` and
``step(inputs: dict) -> dict`` (physical units), so closed-loop runs and the SIL
compare maps and dynamic controllers through the same harness.
"""

from .common import Port, check_c_name
from .files import (EcuSet, load_element, load_set, make_set, parse_element, save_element,
                    save_set)
from .hammerstein import HammersteinWienerController, InputNonlinearity, LinearBlock
from .lookup import Axis, LookupMap
from .pi import PIController
from .polynomial import PolynomialController, Regressor, Term, volterra_eq314

__all__ = [
    "Axis", "EcuSet", "HammersteinWienerController", "InputNonlinearity", "LinearBlock",
    "LookupMap", "PIController", "PolynomialController", "Port", "Regressor", "Term",
    "check_c_name", "load_element", "load_set", "make_set", "parse_element", "save_element",
    "save_set", "volterra_eq314",
]
