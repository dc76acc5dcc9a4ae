# The virtual engine: parameters, FMU build, running an FMU, bring-your-own port maps.
"""Virtual engine stage.

>>> from dyncal_gen.engine import load_engine, shipped_engines
>>> shipped_engines()[:1]
['passenger-1.5l']
"""

from .params import PARAMETERS, EngineParameters, load_engine, shipped_engines
from .portmap import PortMap
from .runner import EngineSim, settle, simulate

__all__ = ["PARAMETERS", "EngineParameters", "EngineSim", "PortMap", "load_engine", "settle",
           "shipped_engines", "simulate"]
