# The common shape of a fixed-point element design and the dispatch from element kind to designer.
"""What every designer (polynomial, look-up, Hammerstein-Wiener, PI) produces.

A :class:`Design` holds everything the renderer, the bit-exact model and the
report need: the raw I/O conversions, the C template and its context, the state
struct fields, the fixed-point report, and a factory for the bit-exact model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from .ports import InputConversion, OutputConversion


@dataclass(frozen=True)
class StateField:
    """One member of a controller's state struct."""

    ctype: str
    """C type (``int32_t``, ``uint8_t``)."""
    name: str
    """Member name."""
    length: int
    """Array length (0 = scalar)."""
    comment: str
    """What it holds, with its Q format."""


@dataclass(frozen=True)
class Calibration:
    """One calibratable constant or table of the generated C (and its A2L CHARACTERISTIC)."""

    symbol: str
    """C symbol (external linkage, so a linker map gives its address)."""
    ctype: str
    """Element type: int32_t, int16_t or uint16_t."""
    shape: tuple
    """() for a scalar, (n,) for a curve or block, (n, m) for a map."""
    values: object
    """Stored integers (int, list or list of lists)."""
    comment: str
    """What it is, with its Q format."""
    a2l_kind: str
    """VALUE, VAL_BLK, CURVE, MAP or AXIS_PTS."""
    factor: float
    """Physical value = stored * factor + offset."""
    offset: float = 0.0
    """See ``factor``."""
    unit: str = "-"
    """Physical unit."""
    axes: tuple = ()
    """For CURVE/MAP: per axis ``{"signal", "ref"}`` (AXIS_PTS symbol) or ``{"signal", "fix": [...]}``."""
    axis_names: tuple = ()
    """Input signal of each axis (for comments)."""


@dataclass
class Design:
    """Fixed-point design of one element."""

    name: str
    """Element name (C identifier)."""
    kind: str
    """Element kind (polynomial, lookup, hammerstein_wiener, pi)."""
    element: object
    """The float element it implements."""
    inputs: list[InputConversion]
    """Input conversions, in ABI order."""
    output: OutputConversion
    """Output conversion."""
    template: str
    """C source template."""
    context: dict
    """Template context specific to the kind."""
    state_fields: list[StateField]
    """State struct members (empty list -> a one-byte placeholder, C forbids empty structs)."""
    report: dict
    """Fixed-point report (JSON-able)."""
    calibration: list = field(default_factory=list)
    """Calibratable data (:class:`Calibration`), emitted in the C and listed in the A2L."""
    model_factory: Callable[[], object] = field(repr=False, default=None)
    """Returns a fresh bit-exact model with ``init(lanes)`` and ``step(raw dict) -> raw array``."""

    def model(self):
        """A fresh bit-exact model."""
        return self.model_factory()


def design_element(element) -> Design:
    """Dispatch to the designer of the element's kind."""
    import importlib
    module = {"polynomial": "poly", "lookup": "lut", "hammerstein_wiener": "hw", "pi": "pi"}[element.kind]
    return importlib.import_module(f"{__package__}.{module}").design(element)
