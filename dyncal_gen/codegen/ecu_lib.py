# Loading a generated ECU library (libdyncal_ecu_<set>.so) with ctypes, in raw or physical units.
"""The compiled ECU behind the same ``init()`` / ``step(dict) -> dict`` interface as the float references.

The library describes itself (``dyncal_ecu_input_names``, ``dyncal_ecu_output_names``,
``dyncal_ecu_state_size``), so nothing else is needed to drive it; the raw
scalings are :func:`~dyncal_gen.codegen.fixpt.io_scaling` (the same as the DBC
and the A2L).

Examples
--------
>>> ecu = EcuLibrary("build/ecu/lib/libdyncal_ecu_dynamic.so")   # doctest: +SKIP
>>> ecu.init()                                                    # doctest: +SKIP
>>> ecu.step({"n_eng": 1800.0, "tq_dem": 150.0})                  # doctest: +SKIP
{'m_inj': 37.3, 'soi': -7.1, 'egr_pos': 21.0, 'vgt_pos': 58.4}
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

from ..errors import UserInputError
from .fixpt import io_scaling


class EcuLibrary:
    """A generated ECU shared library, stepped through ctypes.

    Parameters
    ----------
    path : path-like
        ``lib/libdyncal_ecu_<set>.so`` from ``dyncal codegen --verify``.
    """

    def __init__(self, path: str | os.PathLike):
        path = Path(path)
        if not path.is_file():
            raise UserInputError("ECU library not found (run dyncal codegen --verify)", source=str(path))
        self.lib = ctypes.CDLL(str(path.resolve()))
        for fn in ("dyncal_ecu_set_name", "dyncal_ecu_input_names", "dyncal_ecu_output_names"):
            getattr(self.lib, fn).restype = ctypes.c_char_p
        self.lib.dyncal_ecu_state_size.restype = ctypes.c_uint32
        self.set_name = self.lib.dyncal_ecu_set_name().decode()
        self.inputs = tuple(self.lib.dyncal_ecu_input_names().decode().split(","))
        self.outputs = tuple(self.lib.dyncal_ecu_output_names().decode().split(","))
        self._In = type("In", (ctypes.Structure,), {"_fields_": [(s, ctypes.c_uint16) for s in self.inputs]})
        self._Out = type("Out", (ctypes.Structure,), {"_fields_": [(s, ctypes.c_uint16) for s in self.outputs]})
        self.lib.dyncal_ecu_init.argtypes = [ctypes.c_void_p]
        self.lib.dyncal_ecu_step.argtypes = [ctypes.c_void_p, ctypes.POINTER(self._In), ctypes.POINTER(self._Out)]
        self.state = ctypes.create_string_buffer(int(self.lib.dyncal_ecu_state_size()))
        self._x, self._y = self._In(), self._Out()
        self.init()

    def init(self) -> None:
        """Reset every controller of the set."""
        self.lib.dyncal_ecu_init(self.state)

    def step_raw(self, raw: dict) -> dict:
        """One period on raw integers: ``{input: raw}`` -> ``{actuator: raw}``."""
        for s in self.inputs:
            setattr(self._x, s, int(raw[s]))
        self.lib.dyncal_ecu_step(self.state, ctypes.byref(self._x), ctypes.byref(self._y))
        return {s: int(getattr(self._y, s)) for s in self.outputs}

    def step(self, inputs: dict) -> dict:
        """One period in physical units (inputs rounded to their raw scaling, outputs decoded)."""
        raw = {s: io_scaling(s).raw_of(float(inputs[s])) for s in self.inputs}
        return {s: io_scaling(s).phys_of(v) for s, v in self.step_raw(raw).items()}
