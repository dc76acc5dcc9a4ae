# Shared pytest fixtures: the built engine FMUs (built once per session) and a CLI runner.
from __future__ import annotations

import subprocess
import sys

import pytest


def run_cli(*args: str, check: bool = False, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run ``dyncal ARGS`` in a fresh interpreter, as a user would, capturing output."""
    proc = subprocess.run([sys.executable, "-m", "dyncal_gen", *args], capture_output=True,
                          text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"dyncal {' '.join(args)} exited {proc.returncode}: {proc.stderr}")
    return proc


@pytest.fixture(scope="session")
def cli():
    """The :func:`run_cli` helper as a fixture."""
    return run_cli
