# Jinja templates shipped inside the wheel: C, FMU model description, A2L, DBC, report HTML.
"""Access to the project's Jinja templates.

>>> env = environment()
>>> env.trim_blocks
True
"""

from __future__ import annotations

from pathlib import Path

import jinja2

TEMPLATE_DIR = Path(__file__).resolve().parent


def environment() -> jinja2.Environment:
    """A Jinja environment over this folder with whitespace control on and undefined names fatal."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
        autoescape=False,
    )
    # repr() of a float is the shortest string that reads back to the same double: exact
    # constants in C and XML without a formatting choice per template.
    env.filters["repr"] = repr
    return env


def render(name: str, **context) -> str:
    """Render template ``name`` (path relative to this folder) with ``context``."""
    return environment().get_template(name).render(**context)
