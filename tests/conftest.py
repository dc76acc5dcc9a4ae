# Shared pytest fixtures: the built engine FMUs (built once per session) and a CLI runner.
from __future__ import annotations

import os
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


@pytest.fixture(scope="session", autouse=True)
def _private_fmu_cache(tmp_path_factory):
    """Keep built FMUs of the test run out of the user's cache (the CLI reads DYNCAL_CACHE)."""
    os.environ["DYNCAL_CACHE"] = str(tmp_path_factory.mktemp("dyncal-cache"))
    yield


@pytest.fixture(scope="session")
def cli():
    """The :func:`run_cli` helper as a fixture."""
    return run_cli


@pytest.fixture(scope="session")
def engine_fmu(tmp_path_factory):
    """passenger-1.5l built from source through fmpy's CMake build, once per test session."""
    from dyncal_gen.engine.build import build_fmu

    return build_fmu("passenger-1.5l", tmp_path_factory.mktemp("fmu") / "passenger-1.5l.fmu")


@pytest.fixture(scope="session")
def v6_fmu(tmp_path_factory):
    """v6-3.0l built from source, once per test session."""
    from dyncal_gen.engine.build import build_fmu

    return build_fmu("v6-3.0l", tmp_path_factory.mktemp("fmu") / "v6-3.0l.fmu")


@pytest.fixture(scope="session")
def fueling_run(tmp_path_factory, engine_fmu):
    """The shipped fueling APRBS plan played on passenger-1.5l once per session (test-bed outputs)."""
    from pathlib import Path

    from dyncal_gen.testbed.session import run_session

    from dyncal_gen.testbed.plan import SHIPPED_PLANS

    plan = SHIPPED_PLANS / "fueling_aprbs.toml"
    out = tmp_path_factory.mktemp("fueling-run")
    summary = run_session(plan, out, engine_fmu)
    return out, summary
