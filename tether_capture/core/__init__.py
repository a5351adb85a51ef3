"""The physics core of tether_capture: pure Python + numba, no ROS, no files.

Everything above it (command line, analyses, ROS nodes) calls these functions;
no equation of the paper is written anywhere else.
"""
from . import _numba_cache  # noqa: F401  (must precede every numba-compiled module)
from .arrival import Arrival
from .conic import Conic
from .errors import InputError
from .flyby import (CAPTURE_ECCENTRICITY, RIGID, Flyby, FlybySummary, InitialConditions,
                    IntegrationError, LengthControl, Solution, body_elements, elements_of,
                    point_elements, simulate, solve, summarize)
from .kernels import BODY_MAIN, BODY_PAYLOAD
from .sizing import SizingResult, size_tether
from .system import Material, TetherSystem, area_from_diameter, diameter_from_area

__all__ = [
    "Arrival", "Conic", "InputError", "CAPTURE_ECCENTRICITY", "RIGID", "Flyby", "FlybySummary",
    "InitialConditions", "IntegrationError", "LengthControl", "Solution", "body_elements",
    "elements_of", "point_elements", "simulate", "solve", "summarize", "BODY_MAIN",
    "BODY_PAYLOAD", "SizingResult", "size_tether", "Material", "TetherSystem",
    "area_from_diameter", "diameter_from_area",
]
