# Shared pieces of every controller/map file: signal ports, normalisation, and field validation.
"""Building blocks of the controller and map JSON formats.

Every file written by ``dyncal invert`` / ``dyncal static`` and read by
``dyncal codegen`` has the same header::

    {"format": "dyncal.controller", "version": 1, "kind": "...", "name": "...",
     "sample_time_s": 0.1, "inputs": [PORT, ...], "output": PORT, ...}

where a PORT is ``{"signal": "<canonical name>", "range": [lo, hi],
"norm": {"center": c, "scale": s}}``. ``range`` is the physical span the
element accepts or commands (inside the signal table's range; inputs are
clipped to it, the output is clipped to it) and ``norm`` maps physical to
normalised units, ``x_norm = (x_phys - center) / scale``. ``norm`` is optional;
its default maps ``range`` onto [-1, 1].

The :class:`Checker` turns every malformed field into a
:class:`~dyncal_gen.errors.UserInputError` naming the file, the field and what
was expected.
"""

from __future__ import annotations

import keyword
import math
import re
from dataclasses import dataclass
from typing import Any

from ..errors import UserInputError
from ..signals import SIGNALS

FORMAT_TAG = "dyncal.controller"
"""Value of the ``format`` field of every controller and map file."""

FORMAT_VERSION = 1
"""Version of the format this code reads and writes."""

_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary _Alignas _Alignof _Atomic "
    "_Generic _Noreturn _Static_assert _Thread_local bool true false NULL".split()
)
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def check_c_name(name: Any, source: str | None, field: str, max_len: int = 40) -> str:
    """Return ``name`` if it can become part of a C, A2L and DBC identifier, else refuse it.

    A name must be a C identifier (ASCII letter or underscore, then letters,
    digits, underscores), at most 40 characters, not a C keyword, not starting
    with an underscore (reserved) and not a Python keyword.

    >>> check_c_name("m_inj_volterra", "c.json", "name")
    'm_inj_volterra'
    """
    if not isinstance(name, str) or not _IDENT.match(name):
        raise UserInputError(
            f"expected a C identifier (letters, digits, '_', not starting with a digit), got {name!r}",
            source=source, field=field)
    if name in _C_KEYWORDS or keyword.iskeyword(name):
        raise UserInputError(f"'{name}' is a reserved word in C; choose another name",
                             source=source, field=field)
    if name.startswith("_"):
        raise UserInputError(f"'{name}' starts with '_' (reserved in C); choose another name",
                             source=source, field=field)
    if len(name) > max_len:
        raise UserInputError(f"name '{name}' is longer than {max_len} characters", source=source,
                             field=field)
    return name


class Checker:
    """Field-by-field validation of one JSON document, with the file name in every error.

    Parameters
    ----------
    source : str
        File the document came from (shown in errors).
    """

    def __init__(self, source: str | None):
        self.source = source

    def fail(self, field: str, expected: str, got: Any = None) -> UserInputError:
        """Build the error for ``field`` (returned, so callers ``raise checker.fail(...)``)."""
        suffix = "" if got is None else f", got {got!r}"
        return UserInputError(f"expected {expected}{suffix}", source=self.source, field=field)

    def get(self, obj: dict, key: str, path: str, default: Any = ..., kind: type | tuple = object):
        """``obj[key]``, refusing a missing key (unless ``default`` is given) or a wrong type."""
        field = f"{path}.{key}" if path else key
        if not isinstance(obj, dict):
            raise self.fail(path or "<top>", "a JSON object", type(obj).__name__)
        if key not in obj:
            if default is ...:
                raise self.fail(field, f"a value (field is missing)")
            return default
        val = obj[key]
        if kind is not object and not isinstance(val, kind):
            raise self.fail(field, f"a {_kind_name(kind)}", val)
        return val

    def number(self, val: Any, field: str, lo: float = -math.inf, hi: float = math.inf) -> float:
        """A finite number in ``[lo, hi]``."""
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise self.fail(field, "a finite number", val)
        if not lo <= val <= hi:
            raise self.fail(field, f"a number in [{lo:g}, {hi:g}]", val)
        return float(val)

    def integer(self, val: Any, field: str, lo: int, hi: int) -> int:
        """An integer in ``[lo, hi]``."""
        if isinstance(val, bool) or not isinstance(val, int) or not lo <= val <= hi:
            raise self.fail(field, f"an integer in [{lo}, {hi}]", val)
        return int(val)

    def numbers(self, val: Any, field: str, min_len: int = 1, max_len: int = 4096,
                lo: float = -math.inf, hi: float = math.inf) -> list[float]:
        """A list of finite numbers of length ``min_len..max_len``."""
        if not isinstance(val, list) or not min_len <= len(val) <= max_len:
            raise self.fail(field, f"a list of {min_len}..{max_len} numbers",
                            val if not isinstance(val, list) else f"{len(val)} items")
        return [self.number(v, f"{field}[{i}]", lo, hi) for i, v in enumerate(val)]

    def ascending(self, vals: list[float], field: str) -> list[float]:
        """Refuse a list that is not strictly ascending."""
        for i in range(1, len(vals)):
            if not vals[i] > vals[i - 1]:
                raise self.fail(f"{field}[{i}]", f"strictly ascending breakpoints (> {vals[i - 1]:g})",
                                vals[i])
        return vals

    def signal(self, val: Any, field: str, roles: tuple[str, ...] | None = None) -> str:
        """A canonical signal name, optionally of one of ``roles``."""
        if not isinstance(val, str) or val not in SIGNALS:
            raise self.fail(field, f"a canonical signal name ({', '.join(SIGNALS)})", val)
        if roles is not None and SIGNALS[val].role not in roles:
            raise self.fail(field, f"a signal of role {' or '.join(roles)}", val)
        return val


def _kind_name(kind) -> str:
    names = {dict: "JSON object", list: "list", str: "string", int: "integer", float: "number"}
    if isinstance(kind, tuple):
        return " or ".join(names.get(k, k.__name__) for k in kind)
    return names.get(kind, kind.__name__)


@dataclass(frozen=True)
class Port:
    """One input or the output of a controller or map, in physical and normalised units."""

    signal: str
    """Canonical signal name (dyncal_gen.signals)."""
    lo: float
    """Lower end of the declared physical range (input clipped / output clipped to it)."""
    hi: float
    """Upper end of the declared physical range."""
    center: float
    """Normalisation: ``x_norm = (x_phys - center) / scale``."""
    scale: float
    """Normalisation scale (positive)."""

    @property
    def range(self) -> tuple[float, float]:
        """``(lo, hi)``."""
        return (self.lo, self.hi)

    def normalise(self, phys):
        """Physical -> normalised."""
        return (phys - self.center) / self.scale

    def denormalise(self, norm):
        """Normalised -> physical."""
        return norm * self.scale + self.center

    def to_dict(self) -> dict:
        """JSON form."""
        return {"signal": self.signal, "range": [self.lo, self.hi],
                "norm": {"center": self.center, "scale": self.scale}}

    @classmethod
    def make(cls, signal: str, lo: float | None = None, hi: float | None = None,
             center: float | None = None, scale: float | None = None) -> "Port":
        """A port over ``[lo, hi]`` (default: the signal table's range), normalised onto [-1, 1]."""
        s = SIGNALS[signal]
        lo = s.minimum if lo is None else float(lo)
        hi = s.maximum if hi is None else float(hi)
        center = 0.5 * (lo + hi) if center is None else float(center)
        scale = 0.5 * (hi - lo) if scale is None else float(scale)
        return cls(signal, lo, hi, center, scale)


def read_port(chk: Checker, obj: Any, field: str, roles: tuple[str, ...] | None = None) -> Port:
    """Parse and validate one PORT object."""
    if not isinstance(obj, dict):
        raise chk.fail(field, "a JSON object with 'signal' and 'range'", obj)
    name = chk.signal(chk.get(obj, "signal", field), f"{field}.signal", roles)
    sig = SIGNALS[name]
    rng = chk.get(obj, "range", field, kind=list)
    lo, hi = chk.numbers(rng, f"{field}.range", 2, 2)
    if not lo < hi:
        raise chk.fail(f"{field}.range", "[lo, hi] with lo < hi", rng)
    if lo < sig.minimum or hi > sig.maximum:
        raise chk.fail(f"{field}.range", f"a range inside {name}'s signal range "
                       f"[{sig.minimum:g}, {sig.maximum:g}] {sig.unit}", rng)
    norm = chk.get(obj, "norm", field, default=None)
    if norm is None:
        return Port.make(name, lo, hi)
    center = chk.number(chk.get(norm, "center", f"{field}.norm"), f"{field}.norm.center", -1e6, 1e6)
    scale = chk.number(chk.get(norm, "scale", f"{field}.norm"), f"{field}.norm.scale", 1e-9, 1e6)
    if scale < 1e-6 * (hi - lo):
        raise chk.fail(f"{field}.norm.scale", f"a scale of at least 1e-6 of the range", scale)
    return Port(name, lo, hi, center, scale)


def read_header(chk: Checker, doc: Any, kind: str) -> tuple[str, float]:
    """Check ``format``/``version``/``kind`` and return ``(name, sample_time_s)``."""
    if not isinstance(doc, dict):
        raise chk.fail("<top>", "a JSON object", type(doc).__name__)
    fmt = chk.get(doc, "format", "")
    if fmt != FORMAT_TAG:
        raise chk.fail("format", f"'{FORMAT_TAG}'", fmt)
    ver = chk.get(doc, "version", "")
    if ver != FORMAT_VERSION:
        raise chk.fail("version", f"{FORMAT_VERSION} (the version this dyncal reads)", ver)
    if chk.get(doc, "kind", "") != kind:
        raise chk.fail("kind", f"'{kind}'", doc.get("kind"))
    name = check_c_name(chk.get(doc, "name", ""), chk.source, "name")
    ts = chk.number(chk.get(doc, "sample_time_s", "", default=0.1), "sample_time_s", 1e-4, 10.0)
    return name, ts


def header(kind: str, name: str, sample_time_s: float) -> dict:
    """The common header of a document being written."""
    return {"format": FORMAT_TAG, "version": FORMAT_VERSION, "kind": kind, "name": name,
            "sample_time_s": sample_time_s}
