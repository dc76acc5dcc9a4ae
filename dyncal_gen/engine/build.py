# Build the virtual engine as an FMI 2.0 Co-Simulation FMU from its C sources (fmpy + CMake).
"""Render the engine's configuration header and model description from the Python tables,
package the C sources as a source FMU, compile the platform binary with fmpy's CMake build,
and write the FMU (sources and binary) atomically.

Examples
--------
>>> from dyncal_gen.engine.build import build_fmu
>>> path = build_fmu("passenger-1.5l", "/tmp/engine.fmu")     # doctest: +SKIP
"""

from __future__ import annotations

import hashlib
import io
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..errors import UserInputError
from ..fileio import write_bytes_atomic
from ..signals import ACTUATORS, DIAGNOSTICS, MEASURED, SETPOINTS, SIGNALS
from .params import PARAMETERS, EngineParameters, load_engine

CSRC = Path(__file__).resolve().parent / "csrc"
MODEL_IDENTIFIER = "dyncal_engine"
SOURCES = ("engine_model.c", "fmu2_cosim.c")
HEADERS = ("engine_model.h",)

#: FMU inputs, in value-reference order: speed, the four actuators, the two set-points.
INPUTS = ("n_eng", *ACTUATORS, *SETPOINTS)
#: FMU outputs, in value-reference order: the measured signals, then the diagnostics.
OUTPUTS = (*MEASURED, *DIAGNOSTICS)
VR_INPUT0, VR_OUTPUT0, VR_PARAM0 = 0, 100, 1000

#: Start values of the inputs (a warm idle-ish point, air-path loops idle).
INPUT_START = {"n_eng": 1500.0, "m_inj": 10.0, "soi": -6.0, "egr_pos": 0.0, "vgt_pos": 60.0,
               "p_boost_sp": 120.0, "egr_rate_sp": 0.0}


@dataclass(frozen=True)
class Variable:
    """One FMU scalar variable as the model description lists it."""

    name: str
    vr: int
    causality: str
    variability: str
    initial: str | None
    unit: str
    description: str
    start: float | None


def model_variables(params: EngineParameters) -> list[Variable]:
    """Inputs, outputs and parameters in model-description order."""
    lookup = {**SIGNALS, **DIAGNOSTICS}
    out = [Variable(n, VR_INPUT0 + i, "input", "continuous", None, lookup[n].unit,
                    lookup[n].description, INPUT_START[n]) for i, n in enumerate(INPUTS)]
    out += [Variable(n, VR_OUTPUT0 + i, "output", "continuous", "calculated", lookup[n].unit,
                     lookup[n].description, None) for i, n in enumerate(OUTPUTS)]
    out += [Variable(p.name, VR_PARAM0 + i, "parameter", "fixed", "exact", p.unit, p.description,
                     params.values[p.name]) for i, p in enumerate(PARAMETERS)]
    return out


def _guid(params: EngineParameters) -> str:
    h = hashlib.sha256()
    for name in (*SOURCES, *HEADERS):
        h.update((CSRC / name).read_bytes())
    h.update(repr(sorted(params.values.items())).encode())
    h.update(repr((INPUTS, OUTPUTS)).encode())
    return "{" + str(uuid.UUID(bytes=h.digest()[:16], version=5)) + "}"


def render_sources(params: EngineParameters) -> dict[str, bytes]:
    """All files of the source FMU, keyed by their path inside the archive."""
    from templates import render

    guid = _guid(params)
    lookup = {**SIGNALS, **DIAGNOSTICS}
    ctx = dict(
        source=Path(params.source).name, guid=guid, engine_name=params.name,
        description=params.description, version=__version__, model_identifier=MODEL_IDENTIFIER,
        vr_input0=VR_INPUT0, vr_output0=VR_OUTPUT0, vr_param0=VR_PARAM0,
        inputs=[lookup[n] for n in INPUTS], outputs=[lookup[n] for n in OUTPUTS],
        parameters=PARAMETERS, values=params.values, input_start=INPUT_START,
    )
    variables = model_variables(params)
    n_in = len(INPUTS)
    ctx.update(
        variables=variables, sources=list(SOURCES),
        units=sorted({v.unit for v in variables}),
        output_indices=[n_in + 1 + i for i in range(len(OUTPUTS))],
    )
    files = {"modelDescription.xml": render("fmu/modelDescription.xml.j2", **ctx).encode(),
             "sources/engine_config.h": render("fmu/engine_config.h.j2", **ctx).encode()}
    for name in (*SOURCES, *HEADERS):
        files[f"sources/{name}"] = (CSRC / name).read_bytes()
    # the FMI headers travel with the sources so that any importer can rebuild the binary
    import fmpy

    fmi_headers = Path(fmpy.__file__).parent / "c-code"
    for name in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
        files[f"sources/{name}"] = (fmi_headers / name).read_bytes()
    return files


def _zip_dir(root: Path) -> bytes:
    """Zip a folder with fixed timestamps and order, so equal content gives equal bytes."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(root).as_posix(), date_time=(2020, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, path.read_bytes())
    return buf.getvalue()


def build_fmu(engine: str | os.PathLike | None, output: str | os.PathLike) -> Path:
    """Build the engine FMU for ``engine`` (shipped name or TOML path) and write it to ``output``.

    Returns the output path. Compiler output is captured; a failed build raises
    :class:`RuntimeError` with the end of the build log.
    """
    params = load_engine(None if engine is None else str(engine))
    output = Path(output)
    if output.suffix != ".fmu":
        raise UserInputError("expected an output file ending in .fmu", source=str(output), field="-o")
    with tempfile.TemporaryDirectory(prefix="dyncal-fmu-") as tmp:
        unzipdir = Path(tmp) / "fmu"
        for rel, data in render_sources(params).items():
            dest = unzipdir / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_bytes(data)
        build_dir = Path(tmp) / "build"
        build_dir.mkdir()
        # fmpy's build prints CMake's output on our stdout; a child process keeps --json clean
        code = ("import sys; from fmpy.build import build_platform_binary; "
                "build_platform_binary(sys.argv[1], sys.argv[2])")
        proc = subprocess.run([sys.executable, "-c", code, str(unzipdir), str(build_dir)],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            tail = (proc.stdout + proc.stderr)[-2000:]
            raise RuntimeError(f"FMU build failed:\n{tail}")
        shutil.rmtree(build_dir)
        write_bytes_atomic(output, _zip_dir(unzipdir))
    return output


def cache_dir() -> Path:
    """Folder for built FMUs (``$DYNCAL_CACHE`` or ``~/.cache/dyncal``)."""
    return Path(os.environ.get("DYNCAL_CACHE", Path.home() / ".cache" / "dyncal"))


def cached_fmu(engine: str | os.PathLike | None = None) -> Path:
    """The FMU for ``engine``, built once per distinct source and parameter content.

    The file name carries a hash of everything the FMU is made from, so an edited
    engine TOML or model source builds a new FMU and never reuses a stale one.
    """
    params = load_engine(None if engine is None else str(engine))
    digest = hashlib.sha256()
    for rel, data in sorted(render_sources(params).items()):
        digest.update(rel.encode())
        digest.update(data)
    path = cache_dir() / "fmu" / f"{params.name}-{digest.hexdigest()[:16]}.fmu"
    if not path.is_file():
        build_fmu(engine, path)
    return path
