# Name safety: every name reaching C, A2L or DBC is a plain identifier, never code.
"""Checks on names that end up in generated C, A2L and DBC text.

Element and set names come from user files; they become parts of C function and
type names, A2L object names and DBC identifiers. Anything that is not a plain
C identifier (or is a keyword) is refused with a :class:`UserInputError`, so no
file can inject text into the generated code.

>>> check_symbol("dyncal_m_inj_map_values")
'dyncal_m_inj_map_values'
"""

from __future__ import annotations

from ..controllers.common import check_c_name
from ..errors import UserInputError

__all__ = ["check_c_name", "check_dbc_name", "check_symbol"]


def check_symbol(name: str, source: str | None = None, field: str = "symbol") -> str:
    """A generated C symbol (may exceed the 40-character limit on user names, up to 63)."""
    return check_c_name(name, source, field, max_len=63)


def check_dbc_name(name: str, source: str | None = None, field: str = "name") -> str:
    """A DBC message or signal name (C identifier, at most 32 characters)."""
    check_c_name(name, source, field)
    if len(name) > 32:
        raise UserInputError(f"DBC names are at most 32 characters, got '{name}'", source=source, field=field)
    return name
