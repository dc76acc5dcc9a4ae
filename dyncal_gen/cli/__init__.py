# The `dyncal` command: a small registry; each subcommand lives in its own module.
"""Command-line entry point.

Each subcommand is one module in this package exposing ``register(subparsers)``
(which adds its parser and sets ``func``); modules are discovered, so adding a
verb means adding one file. Exit codes: 0 success, 2 bad input (one
line on stderr, no traceback), 1 internal failure.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import pkgutil
import sys

from ..errors import UserInputError



def _subcommand_modules() -> list[str]:
    """Names of the subcommand modules in this package (private modules start with '_')."""
    here = os.path.dirname(__file__)
    return sorted(m.name for m in pkgutil.iter_modules([here]) if not m.name.startswith("_"))


class _Parser(argparse.ArgumentParser):
    """Argument parser whose usage errors are one line and exit code 2."""

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The full parser with every registered subcommand."""
    parser = _Parser(prog="dyncal", description="Dynamic engine calibration toolchain.")
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"dyncal {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in _subcommand_modules():
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def emit_json(obj) -> None:
    """Print one JSON object on stdout (the ``--json`` contract of every measuring verb)."""
    sys.stdout.write(json.dumps(obj, sort_keys=True) + "\n")
    sys.stdout.flush()


def main(argv: list[str] | None = None) -> int:
    """Run ``dyncal``; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        rc = args.func(args)
    except UserInputError as exc:
        print(f"dyncal {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"dyncal {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # internal failure: short line unless debugging
        if os.environ.get("DYNCAL_DEBUG"):
            raise
        print(f"dyncal {args.command}: internal error: {type(exc).__name__}: {exc}"
              " (set DYNCAL_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
