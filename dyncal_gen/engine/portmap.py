# Port maps: canonical signal names -> a user FMU's own variables, with unit scale and offset.
"""Bring-your-own FMU.

A GT-POWER, WAVE-RT or Modelica export rarely uses our names or units. A port-map
TOML says, per canonical signal, which FMU variable carries it and how its unit
converts::

    # canonical = scale * fmu_value + offset   (in both directions)
    [inputs.n_eng]
    variable = "EngineSpeed"   # rad/s in the FMU
    scale = 9.549296585513721  # rad/s -> rpm

    [outputs.tq_brk]
    variable = "BrakeTorque_kNm"
    scale = 1000.0

    [parameters]               # optional: FMU parameters set before initialisation
    "Ambient.p" = 101325.0

Examples
--------
>>> pm = PortMap.identity()
>>> pm.fmu_name("tq_brk"), pm.scale_offset("tq_brk")
('tq_brk', (1.0, 0.0))
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserInputError
from ..fileio import read_toml
from ..signals import DIAGNOSTICS, SIGNALS


@dataclass(frozen=True)
class Port:
    """How one canonical signal maps onto an FMU variable."""

    variable: str
    """FMU variable name."""
    scale: float = 1.0
    """canonical = scale * fmu_value + offset."""
    offset: float = 0.0
    """See ``scale``."""


@dataclass(frozen=True)
class PortMap:
    """Canonical name -> :class:`Port` for inputs and outputs; ``None`` maps mean identity."""

    inputs: dict | None = None
    """Canonical input name -> Port; ``None``: every FMU variable named like a signal."""
    outputs: dict | None = None
    """Canonical output name -> Port; ``None``: as for inputs."""
    parameters: dict = field(default_factory=dict)
    """FMU parameter name -> value set before initialisation."""
    source: str = "<identity>"
    """File the map came from."""

    @classmethod
    def identity(cls) -> "PortMap":
        """The map for FMUs that already use canonical names and units (our own)."""
        return cls()

    @classmethod
    def load(cls, path) -> "PortMap":
        """Read a port-map TOML, refusing unknown signals and non-numeric scalings."""
        path = Path(path)
        doc = read_toml(path)
        for key in doc:
            if key not in ("inputs", "outputs", "parameters"):
                raise UserInputError("unknown table; expected [inputs.*], [outputs.*] or [parameters]",
                                     source=str(path), field=key)
        maps = {}
        for kind in ("inputs", "outputs"):
            maps[kind] = {}
            for name, spec in doc.get(kind, {}).items():
                where = f"{kind}.{name}"
                if name not in SIGNALS and name not in DIAGNOSTICS:
                    raise UserInputError("not a canonical signal name", source=str(path), field=where)
                if not isinstance(spec, dict) or not isinstance(spec.get("variable"), str):
                    raise UserInputError("expected a table with variable = \"FMU name\"",
                                         source=str(path), field=where)
                nums = {}
                for k in ("scale", "offset"):
                    v = spec.get(k, 1.0 if k == "scale" else 0.0)
                    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                        raise UserInputError(f"expected a finite number, got {v!r}", source=str(path),
                                             field=f"{where}.{k}")
                    nums[k] = float(v)
                if nums["scale"] == 0.0:
                    raise UserInputError("scale must not be zero", source=str(path), field=f"{where}.scale")
                extra = set(spec) - {"variable", "scale", "offset"}
                if extra:
                    raise UserInputError(f"unknown key(s) {sorted(extra)}", source=str(path), field=where)
                maps[kind][name] = Port(spec["variable"], nums["scale"], nums["offset"])
        params = doc.get("parameters", {})
        for k, v in params.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise UserInputError("expected a number", source=str(path), field=f"parameters.{k}")
        return cls(maps["inputs"], maps["outputs"], dict(params), str(path))

    # -- lookups ----------------------------------------------------------------------
    def _port(self, name: str) -> Port | None:
        for table in (self.inputs, self.outputs):
            if table is not None and name in table:
                return table[name]
        if self.inputs is None and self.outputs is None:
            return Port(name)
        return None

    def fmu_name(self, name: str) -> str:
        """FMU variable carrying canonical signal ``name``."""
        port = self._port(name)
        if port is None:
            raise UserInputError(f"signal '{name}' is not in the port map", source=self.source)
        return port.variable

    def scale_offset(self, name: str) -> tuple[float, float]:
        """``(scale, offset)`` with canonical = scale * fmu + offset."""
        port = self._port(name)
        return (port.scale, port.offset) if port else (1.0, 0.0)

    def available_inputs(self, variables: dict) -> list[str]:
        """Canonical inputs this FMU can take (FMU variables with causality input)."""
        if self.inputs is not None:
            return list(self.inputs)
        known = {**SIGNALS, **DIAGNOSTICS}
        return [n for n, v in variables.items() if v.causality == "input" and n in known]

    def available_outputs(self, variables: dict) -> list[str]:
        """Canonical outputs this FMU provides."""
        if self.outputs is not None:
            return list(self.outputs)
        known = {**SIGNALS, **DIAGNOSTICS}
        return [n for n, v in variables.items() if v.causality == "output" and n in known]

    def check_against(self, variables: dict, fmu: str) -> None:
        """Refuse a map whose variables the FMU lacks or whose causality is wrong."""
        for kind, table, causality in (("inputs", self.inputs, "input"), ("outputs", self.outputs, "output")):
            for name, port in (table or {}).items():
                var = variables.get(port.variable)
                if var is None:
                    raise UserInputError(f"FMU {fmu} has no variable '{port.variable}'",
                                         source=self.source, field=f"{kind}.{name}")
                if var.causality != causality:
                    raise UserInputError(f"FMU variable '{port.variable}' has causality "
                                         f"'{var.causality}', expected '{causality}'",
                                         source=self.source, field=f"{kind}.{name}")

    def require(self, inputs=(), outputs=(), what: str = "this stage") -> None:
        """Refuse when a signal a stage needs is missing from the FMU."""
        for kind, names, table in (("input", inputs, self.inputs), ("output", outputs, self.outputs)):
            if table is None:
                continue
            missing = [n for n in names if n not in table]
            if missing:
                raise UserInputError(f"{what} needs {kind}(s) {', '.join(missing)}, not in the port map",
                                     source=self.source)
