# Transient test bed (the thesis's Transient Testing Platform): fuel loop, plan player, logging.
"""Test-bed stage: plays plans on an engine FMU with the dynamometer imposing speed."""

from .fuel_loop import FuelLoopSettings, TorqueFuelLoop

__all__ = ["FuelLoopSettings", "TorqueFuelLoop"]
