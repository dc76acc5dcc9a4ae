"""dyncal: dynamic calibration of engine controllers, shipped as fixed-point C.

Stages (each a subpackage or module): engine, cycles, excite/testbed, identify,
optimise, invert, static, codegen, sil (package ``ecu_sim``), report, sweep.
"""

__version__ = "0.1.0"
