# Compiling the generated C: host shared libraries, sanitizer builds, Cortex-M4 sizes, cppcheck.
"""Drive gcc (and, when installed, arm-none-eabi-gcc and cppcheck) on generated sources.

Compiler diagnostics are never hidden: a failed build raises
:class:`BuildError` carrying the compiler's output.

>>> "-Werror" in HOST_FLAGS
True
"""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..fileio import write_text_atomic

HOST_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wsign-conversion",
              "-Werror")
"""Warning flags every host build uses (warnings are errors)."""

ARM_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=soft", "-Os", "-ffunction-sections",
             "-fdata-sections")
"""Cortex-M4 flags (soft float ABI: any floating-point use would pull in __aeabi_f*/d* helpers)."""

SANITIZE_FLAGS = ("-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-g", "-O1")
"""Flags of the UBSan + ASan build used in the tests."""

SOFT_FLOAT = re.compile(r"__aeabi_(f|d|[ilu]2[fd]|[fd]2)|__(add|sub|mul|div)[sd]f3|__float|__fix|"
                        r"__extend|__trunc")
"""Names of the ARM EABI / libgcc floating-point helpers."""


class BuildError(RuntimeError):
    """A compiler or tool failed; the message holds its output."""


def _run(cmd: list[str], cwd: Path | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}{proc.stderr}")
    return proc


def compile_shared(sources: list[Path], out: Path, include: Path, extra: tuple = ()) -> list[str]:
    """Build a shared library with :data:`HOST_FLAGS`; returns the command used."""
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = ["gcc", *HOST_FLAGS, "-O2", "-fPIC", "-shared", f"-I{include}", *extra,
           *[str(s) for s in sources], "-o", str(out)]
    _run(cmd)
    return cmd


def compile_program(sources: list[Path], out: Path, include: Path, extra: tuple = ()) -> list[str]:
    """Build an executable (e.g. the sanitizer driver)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = ["gcc", *HOST_FLAGS, f"-I{include}", *extra, *[str(s) for s in sources], "-o", str(out)]
    _run(cmd)
    return cmd


class VerifyLibrary:
    """ctypes view of a library built from the element sources plus dyncal_verify.c."""

    def __init__(self, path: Path):
        self.lib = ctypes.CDLL(str(path))

    def run(self, name: str, raw_in: np.ndarray) -> np.ndarray:
        """Run element ``name`` on ``raw_in`` of shape (steps, lanes, n_inputs); returns (steps, lanes)."""
        raw_in = np.ascontiguousarray(raw_in, dtype=np.uint16)
        steps, lanes, _ = raw_in.shape
        out = np.zeros((steps, lanes), dtype=np.uint16)
        fn = getattr(self.lib, f"dyncal_verify_{name}")
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint32, ctypes.c_uint32]
        rc = fn(raw_in.ctypes.data, out.ctypes.data, lanes, steps)
        if rc != 0:
            raise BuildError(f"dyncal_verify_{name} returned {rc} (too many lanes?)")
        return out


def arm_available() -> bool:
    """True if the Cortex-M toolchain is installed."""
    return all(shutil.which(t) for t in ("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm"))


def arm_measure(sources: list[Path], include: Path, objdir: Path) -> dict:
    """Compile for Cortex-M4, sum section sizes and look for soft-float helper symbols."""
    objdir.mkdir(parents=True, exist_ok=True)
    objs = []
    for src in sources:
        obj = objdir / (src.stem + ".o")
        _run(["arm-none-eabi-gcc", *HOST_FLAGS, *ARM_FLAGS, f"-I{include}", "-c", str(src), "-o", str(obj)])
        objs.append(obj)
    size = _run(["arm-none-eabi-size", "-A", *[str(o) for o in objs]]).stdout
    sections = {"text": 0, "rodata": 0, "data": 0, "bss": 0}
    for line in size.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[1].isdigit():
            sec = parts[0]
            for key in sections:
                if sec == f".{key}" or sec.startswith(f".{key}."):
                    sections[key] += int(parts[1])
    nm = _run(["arm-none-eabi-nm", *[str(o) for o in objs]]).stdout
    defined, referenced = set(), set()
    for ln in nm.splitlines():
        parts = ln.split()
        if len(parts) == 2 and parts[0] == "U":
            referenced.add(parts[1])
        elif len(parts) == 3:
            defined.add(parts[2])
    undefined = sorted(referenced - defined)   # what the objects need from outside (libraries)
    soft = [s for s in undefined if SOFT_FLOAT.search(s)]
    return {"flags": ["arm-none-eabi-gcc", *HOST_FLAGS, *ARM_FLAGS],
            "text_bytes": sections["text"], "rodata_bytes": sections["rodata"],
            "data_bytes": sections["data"], "bss_bytes": sections["bss"],
            "flash_bytes": sections["text"] + sections["rodata"] + sections["data"],
            "ram_bytes": sections["data"] + sections["bss"],
            "undefined_symbols": undefined, "soft_float_symbols": soft,
            "objects": [o.name for o in objs]}


def cppcheck_available() -> bool:
    """True if cppcheck is installed."""
    return shutil.which("cppcheck") is not None


def run_cppcheck(sources: list[Path], include: Path, report: Path) -> dict:
    """cppcheck (with the MISRA C 2012 addon when it loads) on ``sources``; full output kept in ``report``."""
    base = ["cppcheck", "--std=c99", "--enable=warning,style,portability", "--inline-suppr",
            "--error-exitcode=0", f"-I{include}", "--quiet",
            "--template={file}:{line}: {severity}: {id}: {message}"]
    files = [str(s) for s in sources]
    run = subprocess.run(base + ["--addon=misra", *files], capture_output=True, text=True)
    text = run.stdout + run.stderr
    used_misra = run.returncode == 0 and "Failed to load" not in text and "Did not find addon" not in text
    if not used_misra:
        run = subprocess.run(base + files, capture_output=True, text=True)
        text = run.stdout + run.stderr
    write_text_atomic(report, text)
    lines = [ln for ln in text.splitlines()
             if re.search(r": (error|warning|style|portability|performance|information): ", ln)]
    rules: dict[str, int] = {}
    for ln in lines:
        m = re.search(r"misra-c2012-[\d.]+", ln)
        if m:
            rules[m.group(0)] = rules.get(m.group(0), 0) + 1
    return {"report": report.name, "misra_addon": used_misra, "findings": len(lines),
            "misra_findings": sum(rules.values()), "misra_rules": dict(sorted(rules.items())),
            "errors": sum(1 for ln in lines if ": error: " in ln),
            "warnings": sum(1 for ln in lines if ": warning: " in ln)}
