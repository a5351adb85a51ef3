"""The physics core of tether_capture: pure Python + numba, no ROS, no files.

Everything above it (command line, analyses, ROS nodes) calls these functions;
no equation of the paper is written anywhere else.
"""
import importlib

from . import _numba_cache  # noqa: F401  (must precede every numba-compiled module)

# name -> the core module defining it, imported at first use (PEP 562): a command that needs only
# the arrival conditions (tether-capture arrival) does not load numpy, numba and scipy.
_WHERE = {
    "Arrival": "arrival", "Conic": "conic", "InputError": "errors",
    **dict.fromkeys(("CAPTURE_ECCENTRICITY", "RIGID", "Flyby", "FlybySummary", "InitialConditions",
                     "IntegrationError", "LengthControl", "Solution", "body_elements", "elements_of",
                     "point_elements", "simulate", "solve", "summarize"), "flyby"),
    **dict.fromkeys(("BODY_MAIN", "BODY_PAYLOAD"), "kernels"),
    **dict.fromkeys(("SizingResult", "size_tether"), "sizing"),
    **dict.fromkeys(("Material", "TetherSystem", "area_from_diameter", "diameter_from_area"), "system"),
}


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    globals()[name] = value
    return value


__all__ = [
    "Arrival", "Conic", "InputError", "CAPTURE_ECCENTRICITY", "RIGID", "Flyby", "FlybySummary",
    "InitialConditions", "IntegrationError", "LengthControl", "Solution", "body_elements",
    "elements_of", "point_elements", "simulate", "solve", "summarize", "BODY_MAIN",
    "BODY_PAYLOAD", "SizingResult", "size_tether", "Material", "TetherSystem",
    "area_from_diameter", "diameter_from_area",
]


def __dir__():
    return sorted(set(globals()) | set(__all__))
