# Error types shared by every stage: user-input errors (exit 2) vs internal failures (exit 1).
"""Exceptions that carry a one-line, user-facing message.

The CLI maps :class:`UserInputError` to exit code 2 and prints only its message,
so every check on files, fields and values raises it with the file, the field and
what was expected.
"""

from __future__ import annotations


class UserInputError(Exception):
    """Bad input from the user: a file, field or value that is not what was expected.

    Parameters
    ----------
    message : str
        Full sentence shown to the user.
    source : str, optional
        File (or option) the problem is in; prefixed to the message.
    field : str, optional
        Field, column or key inside ``source``.

    Examples
    --------
    >>> str(UserInputError("expected a number, got 'abc'", source="e.toml", field="V_d"))
    "e.toml: field 'V_d': expected a number, got 'abc'"
    """

    def __init__(self, message: str, source: str | None = None, field: str | None = None):
        self.source = source
        self.field = field
        parts = []
        if source:
            parts.append(str(source))
        if field:
            parts.append(f"field '{field}'")
        parts.append(message)
        super().__init__(": ".join(parts))
