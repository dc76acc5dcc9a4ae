# Static speed x torque map calibration (the conventional baseline): DoE, models, grid NLP, maps.
"""``dyncal static``: production-style look-up maps made the way calibration engineers make them.

>>> from dyncal_gen.static import StaticSettings, parse_grid
>>> StaticSettings(grid=parse_grid("6x6")).grid
(6, 6)
"""

from .calibrate import StaticResult, calibrate, make_maps, speed_axis
from .grid import fill_infeasible, residence_weights
from .output import run_static, score_maps, write_result
from .settings import VARIANTS, Bounds, DoeSettings, StaticSettings, parse_grid

__all__ = ["VARIANTS", "Bounds", "DoeSettings", "StaticResult", "StaticSettings", "calibrate",
           "fill_infeasible", "make_maps", "parse_grid", "residence_weights", "run_static",
           "score_maps", "speed_axis", "write_result"]
