"""Scenario files: ROS 2 params-file YAML, validated before anything runs.

A scenario is a ROS 2 params file: a ``/**: ros__parameters:`` block (it applies
to every node of the suite) and/or node-keyed blocks (``tether_dynamics:
ros__parameters: ...``), so that the same file goes to ``tether-capture run`` and,
with ``--ros-args --params-file``, to each node started on its own. Each
parameter has a type, a default (or is required) and a range; ``load_scenario``
reports the first problem as one line naming the parameter. ``NODE_PARAMETERS``
says which node declares which parameter (each node declares only those).
Nothing here imports ROS: the command line, the in-core runner and the nodes
all use the same ``Scenario``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import data
# Flyby and LengthControl (the integrator's modules, numba) are imported where they are used, so
# that a node needing only the schema and its checks (the release monitor) starts without them
from .core import InputError, TetherSystem
from .core import schema
from .core.capture import DESIGN_MARGIN_ECCENTRICITY


# The scenario's parameters (core/schema.py's entries), the planets and the capture margin given here
SCHEMA = schema.view(schema.SCENARIO, planet={"choices": data.planet_names},
                     capture_eccentricity={"default": DESIGN_MARGIN_ECCENTRICITY})
# Parameters of how a node takes part in a run (not of the physics); in params files too.
RUN_SCHEMA = schema.RUN
ALL_SCHEMA = {**SCHEMA, **RUN_SCHEMA}

_SYSTEM = ("planet", "tether_length_m", "tether_mass_kg", "main_spacecraft_mass_kg", "payload_mass_kg")
# the tension actuator (core/actuator.py) and the cutter's delay: the Monte Carlo's dispersions' names
ACTUATOR = ("tension_bias_n", "tension_lag_s", "tension_noise_n", "tension_saturation_n", "release_time_s")
# what no ROS parameter holds as it is written (a list of mappings, a mapping): JSON text for the nodes
STRUCTURED = ("faults", "sensor")
_FLYBY = _SYSTEM + ("theta0_deg", "theta_rate0_deg_s", "phi0_deg", "phi_rate0_deg_s", "asymptote_margin_deg")

# What each node declares: only the parameters it uses.
NODE_PARAMETERS = {
    "tether_dynamics": _FLYBY + ("step_s", "mode", "real_time_factor", "controller", "gravity", "tether_model",
                                 "young_modulus_pa", "damping_ratio", "tabulated_length", "elastic_start",
                                 "tension_max_n",
                                 "command_timeout_s", "max_stale_steps", "rtol", "atol",
                                 "start_timeout_s", "lockstep_participants", "min_state_subscribers",
                                 "start_paused") + ACTUATOR + ("faults", "sensor", "noise_seed"),
    "tether_controller": _SYSTEM + ("controller_law", "k1", "k2", "tension_min_n", "tension_max_n", "sensor"),
    "length_profile": ("planet", "asymptote_margin_deg", "step_s", "tether_length_m", "length_profile"),
    "release_monitor": ("release_policy", "capture_eccentricity", "release_true_anomaly_deg", "release_e2_noise",
                        "noise_seed"),
}
# Parameters a node accepts changes of while it runs (the others are read-only).
LIVE_PARAMETERS = {"tether_controller": ("k1", "k2", "tension_min_n", "tension_max_n")}
# Parameters every ROS node has (a params file may set them).
ROS_BUILTIN_PARAMETERS = ("use_sim_time",)


def ros_parameters(values: dict) -> dict:
    """``values`` as ROS parameters take them: ``faults:`` and ``sensor:`` as JSON text (left out
    when empty: a node's default is none)."""
    import json
    out = {}
    for name, value in values.items():
        if name in STRUCTURED:
            if value:
                out[name] = value if isinstance(value, str) else json.dumps(value)
        else:
            out[name] = value
    return out


def check_value(name, value, table=None):
    """``value`` as parameter ``name`` of ``table`` (default: the scenario's) takes it (type
    converted), or InputError."""
    return (ALL_SCHEMA if table is None else table)[name].check(value)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: every parameter resolved (defaults filled in)."""

    values: dict
    source: str = "<dict>"

    def __getitem__(self, key):
        return self.values[key]

    def as_params_file(self) -> dict:
        """The params file of the scenario; ``faults:`` and ``sensor:`` as JSON text, left out when
        there are none."""
        return {"/**": {"ros__parameters": ros_parameters(self.values)}}

    def get(self, name):
        """A parameter's value; one this scenario does not hold (a node's partial view) is its default."""
        if name in self.values:
            return self.values[name]
        default = ALL_SCHEMA[name].default
        if default is None:
            raise KeyError(f"{name} is required but not a parameter of {self.source}")
        return default

    def flyby(self, initial: bool = True) -> Flyby:
        """The flyby; ``initial=False``: only its conic and time line matter (zero libration state)."""
        v = self.get
        system = TetherSystem(v("main_spacecraft_mass_kg"), v("payload_mass_kg"), v("tether_length_m"),
                              v("tether_mass_kg"))
        angles = ([math.radians(v(k)) for k in ("theta0_deg", "theta_rate0_deg_s", "phi0_deg", "phi_rate0_deg_s")]
                  if initial else [0.0] * 4)
        return data.paper_flyby(v("planet"), *angles, system=system, margin_rad=math.radians(v("asymptote_margin_deg")))

    def length_profile(self, flyby: Flyby | None = None):
        """(node true anomalies rad, node l_c/L): a single value is a constant profile."""
        fb = self.flyby() if flyby is None else flyby
        vals = np.asarray(self.values["length_profile"], dtype=float)
        if len(vals) == 1:
            return np.array([fb.f_start, fb.f_end]), np.array([vals[0], vals[0]])
        return np.linspace(fb.f_start, fb.f_end, len(vals)), vals

    def continuous_control(self, flyby: Flyby | None = None) -> LengthControl:
        """The in-core closed loop of the same scenario (eq 43, continuous in time)."""
        from .core import LengthControl
        fb = self.flyby() if flyby is None else flyby
        nf, nl = self.length_profile(fb)
        return LengthControl(1, self.values["k1"], self.values["k2"], tuple(nf.tolist()), tuple(nl.tolist()))

    def with_values(self, **changes) -> "Scenario":
        merged = dict(self.values)
        merged.update(changes)
        return scenario_from_dict(merged, self.source)


def _cross_check(values: dict) -> None:
    if "tension_min_n" in values and "tension_max_n" in values and not values["tension_max_n"] > values["tension_min_n"]:
        raise InputError("tension_max_n", values["tension_max_n"], f"> tension_min_n = {values['tension_min_n']:g}")


def scenario_from_dict(params: dict, source: str = "<dict>") -> Scenario:
    values = schema.checked_values(params, SCHEMA)
    _cross_check(values)
    scen = Scenario(values, source)
    scen.flyby()   # geometry checks (tether longer than r_p, ...)
    return scen


def node_scenario(node: str, params: dict, source: str) -> Scenario:
    """The partial scenario of one node: ``params`` holds the values of its declared parameters
    (None where ROS has none: a required parameter not given, or an empty list)."""
    names = NODE_PARAMETERS[node]
    values = {}
    for name in names:
        kind, default = ALL_SCHEMA[name].kind, ALL_SCHEMA[name].default
        value = params.get(name)
        if value is None and kind != "names":
            if default is None:
                raise InputError(name, None, "present (required)")
            value = list(default) if isinstance(default, list) else default
        values[name] = check_value(name, value)
    _cross_check(values)
    scen = Scenario(values, source)
    if "planet" in values:
        scen.flyby(initial="theta0_deg" in values)   # geometry checks
    return scen


def _block_node(key: str):
    """The suite node a params-file key addresses (``tether_dynamics``, ``/sim1/tether_dynamics``,
    ``/**/tether_dynamics``), or None for another key."""
    name = str(key).rstrip("/").rsplit("/", 1)[-1]
    return name if name in NODE_PARAMETERS else None


def params_file_values(raw, source: str = "<text>") -> dict:
    """The merged ``ros__parameters`` of a params file: ``/**`` first, then node-keyed blocks.

    Every name must be a known parameter; in a node-keyed block, one that node declares.
    Values are returned unchecked (``scenario_from_dict`` checks them).
    """
    if not isinstance(raw, dict) or not raw:
        raise InputError("scenario_file", source, "a ROS params file: '/**:' or '<node>:' blocks with ros__parameters")
    merged = {}
    for key in sorted(raw, key=lambda k: k != "/**"):
        node = _block_node(key)
        if key != "/**" and node is None and "*" not in str(key):
            raise InputError("scenario_file", key, "'/**' or a block of a suite node (" + ", ".join(NODE_PARAMETERS) + ")")
        block = raw[key]
        if not isinstance(block, dict) or "ros__parameters" not in block:
            raise InputError(str(key), block, "a mapping with ros__parameters")
        params = block["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise InputError(f"{key}.ros__parameters", params, "a mapping of parameter: value")
        for name, value in params.items():
            if name in ROS_BUILTIN_PARAMETERS:
                continue
            if name not in ALL_SCHEMA:
                raise InputError(str(name), value, "a known parameter (see docs/scenarios.md)")
            if node is not None and name not in NODE_PARAMETERS[node]:
                raise InputError(f"{key}.{name}", value, "a parameter " + node + " declares: "
                                 + ", ".join(NODE_PARAMETERS[node]))
            merged[name] = value
    return merged


def load_scenario(path) -> Scenario:
    """A scenario file (a ROS params file) as the whole suite sees it.

    Node-keyed blocks override ``/**``; the parameters of how nodes take part in a run
    (``RUN_SCHEMA``) are checked here and left to the nodes.
    """
    path = Path(path)
    raw = data.load_yaml(path, "scenario_file")
    merged = params_file_values(raw, str(path))
    for name in RUN_SCHEMA:
        if name in merged:
            check_value(name, merged.pop(name))
    return scenario_from_dict(merged, str(path))


# --- what the nodes and the in-core runner build from a scenario -------------------------
def make_release_monitor(scen: Scenario):
    """The release policy (core/release.py) the release_monitor node and the in-core runner apply."""
    from .core.release import ReleaseMonitor
    return ReleaseMonitor(scen["release_policy"], scen["capture_eccentricity"],
                          math.radians(scen["release_true_anomaly_deg"]), scen["release_e2_noise"], scen["noise_seed"])


def make_tension_law(scen, params):
    """The tension law (core/laws.py, ``controller_law``) of the tether_controller node, the in-core
    runner and the Monte Carlo: ``scen`` a Scenario or its values (the law's gains, the clamps),
    ``params`` the model's parameter vector (a stepper's ``p``)."""
    from .core.laws import law_class
    return law_class(scen["controller_law"]).from_values(params, scen)


def make_stepper(scen: Scenario):
    """The stepper of tether_dynamics and the in-core runner: rigid (core/stepper.py), exact gravity
    or elastic, as the scenario says."""
    from .core.stepper import FlybyStepper
    if scen["tether_model"] == "elastic":
        from .core.elastic import Elasticity, elastic_stepper
        if scen["controller"]:
            raise InputError("tether_model", "elastic", "with controller: false")
        el = Elasticity(scen["young_modulus_pa"], scen["damping_ratio"], scen["tabulated_length"],
                        scen["elastic_start"])
        return with_faults(elastic_stepper(scen.flyby(), data.paper_system().material, el, scen["step_s"],
                                           scen["rtol"], scen["atol"], scen["gravity"]), scen)
    if scen["gravity"] == "exact":
        from .core.exact_stepper import ExactFlybyStepper
        return with_faults(ExactFlybyStepper(scen.flyby(), scen["step_s"], scen["controller"], scen["rtol"],
                                             scen["atol"]), scen)
    return with_faults(FlybyStepper(scen.flyby(), scen["step_s"], scen["controller"], scen["rtol"], scen["atol"]),
                       scen)


def with_faults(stepper, scen: Scenario):
    """``stepper`` with the scenario's actuator (core/actuator.py) and faults (core/faults.py)."""
    from .core.actuator import Actuator
    from .core.faults import FaultSchedule, break_load
    def get(name):
        return check_value(name, scen.get(name))   # a node's partial view: its defaults, checked
    stepper.actuator = Actuator.from_values({k: get(k) for k in ACTUATOR + ("noise_seed",)}, stepper.step_s,
                                            stepper.n_steps)
    stepper.actuator.state[1] = stepper.applied_tension   # its output before the first command
    faults = get("faults")
    load = 0.0
    if any("tension_above_break_fraction" in f for f in faults):
        load = break_load(data.paper_system().material, get("tether_mass_kg"), get("tether_length_m"))
    stepper.faults = FaultSchedule(faults, stepper.step_s, get("release_time_s"),
                                   {"mode": get("mode"), "noise_seed": get("noise_seed")}, load)
    return stepper


def make_sensor(scen):
    """The sensor model (core/sensor.py) of the scenario's ``sensor:``, or None (the controller reads
    the truth)."""
    from .core.sensor import SensorModel
    values = scen.get("sensor")
    return SensorModel(values, scen.flyby(initial=False).params()) if values else None


def commanded_length_ratio(scen_profile, f: float) -> float:
    """l_c / L at true anomaly ``f`` of a scenario's length profile (``Scenario.length_profile``)."""
    from .core import kernels as K
    nf, nl = scen_profile
    return float(K.commanded_length(f, nf, nl))
