"""Every range and every choice of the package's inputs, as named entries: the one schema.

An ``Entry`` is one input: its name (as a message shows it), type, unit, range or choices,
default and description. The tables below are what each kind of input is checked by:

- ``SCENARIO`` and ``RUN``: the parameters of a scenario file (a ROS params file) and of how a
  node takes part in a run (scenario.py, the nodes' descriptors);
- ``CASE``: a control case file (analysis/control.py);
- ``DISPERSION``: the top-level numbers of a dispersion file (analysis/montecarlo.py);
- ``CAMPAIGN``: a campaign file's own keys (analysis/campaign/);
- ``FAULT`` and ``SENSOR``: a scenario's ``faults:`` entries (their kinds, triggers and values)
  and its ``sensor:`` mapping (``check_faults``, ``check_sensor``);
- ``ARGUMENTS``: the ranges of the command line's own options and of the core's and the analyses'
  function arguments that no file holds (cli/_common.py's ``OPTION_RANGES`` is a view of these
  tables: each option names its entry).

and the choices (gravity models, capture rules, integrators, release policies, ...) are the
tuples beside them. A range or a choice written anywhere else is a test failure
(test/core/test_architecture.py). The module imports only the standard library, core/errors.py
and the integrator names (which import nothing), so that the command line checks an option before it
loads the rest of the core. Two kinds of fact stay where they are defined and are given to
the tables by the modules that hold them (``view``): the planet list (config/planets.yaml,
through data.py) and a default that is a rule of the core or an analysis (the capture margin of
core/capture.py, the stable rule's k, an optimiser's floors).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..integrators import DEFAULT_INTEGRATOR, INTEGRATORS  # noqa: F401  (the integrators' one list)
from .errors import InputError, in_range
from .laws import LAWS

INF = math.inf

# --- the choices ------------------------------------------------------------------------------
GRAVITY_MODELS = ("second-order", "exact")            # eqs (13)-(15); exact point-mass gravity
CAPTURE_RULES = ("bound", "margin", "stable", "survives")   # core/capture.py
# the rules a many-run study takes: "survives" propagates each released payload for minutes
CAPTURE_RULES_UNPROPAGATED = tuple(r for r in CAPTURE_RULES if r != "survives")
RELEASE_POLICIES = ("minimum_eccentricity", "first_crossing", "true_anomaly")   # core/release.py
MODES = ("lockstep", "free_run")
TETHER_MODELS = ("rigid", "elastic")
TABULATED_LENGTHS = ("stretched", "unstretched")      # what Table 1's length is of an elastic tether
ELASTIC_STARTS = ("settled", "slack")
OPTIMIZERS = ("dual_annealing", "differential_evolution", "polish")
TRAJECTORY_FORMATS = ("csv", "npz")
BAG_STORAGES = ("mcap", "sqlite3")
# a scenario's faults (core/faults.py): what breaks, and the value each kind takes
FAULT_KINDS = ("tether_severed", "reel_jam", "tension_bias", "tension_lag", "tension_saturation",
               "tension_dropout", "release_delay", "release_failure", "clock_jitter")
FAULT_TRIGGERS = ("at_s", "tension_above_n", "tension_above_break_fraction")
# the faults that end the tether's part in the run (announced as errors; the others degrade it)
FAULTS_ENDING = ("tether_severed", "release_failure")

MAX_MASS_KG = 1e12   # far above any spacecraft; 1e308 kg made the first derivative non-finite


@dataclass(frozen=True)
class Entry:
    """One input: ``name`` (as messages show it), ``kind`` float, int, bool, str, list (of floats,
    each in the range) or "names" (a list of node names); ``default`` None: required; ``unit`` (SI,
    or deg where a person types degrees); a range [low, high] (an open end with
    ``low_open``/``high_open``) or ``choices`` (a tuple, or a function giving one)."""

    name: str
    kind: object
    default: object = None
    unit: str = ""
    low: float = -INF
    high: float = INF
    low_open: bool = False
    high_open: bool = False
    choices: object = None
    description: str = ""

    @property
    def has_range(self) -> bool:
        return self.kind in (float, int, list) and (self.low > -INF or self.high < INF)

    def options(self) -> tuple:
        return tuple(self.choices() if callable(self.choices) else self.choices)

    def range_text(self, scale: float = 1.0) -> str:
        """The range as messages give it, ``[0, 3600]``, in the unit ``1 / scale`` of the entry's."""
        lb, hb = "(" if self.low_open else "[", ")" if self.high_open else "]"
        return f"{lb}{self.low / scale:g}, {self.high / scale:g}{hb}"

    def allowed(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(self.options())
        return self.range_text() if self.has_range else ""

    def within(self, value, shown: str | None = None, scale: float = 1.0, low: float | None = None,
               high: float | None = None) -> float:
        """``value`` (a number in the unit ``1 / scale`` of the entry's) in the range, as a float, or
        InputError naming ``shown`` (default: the entry's name). ``low``, ``high``: a bound known
        only at run time (a planet's surface, a conic's asymptote), in the same unit as ``value``."""
        lo = self.low / scale if low is None else low
        hi = self.high / scale if high is None else high
        return in_range(shown or self.name, value, lo, hi, low_open=self.low_open, high_open=self.high_open)

    def choice(self, value, shown: str | None = None) -> str:
        """``value`` (any case, spaces around) as one of the choices, or InputError."""
        text = value.strip().lower() if isinstance(value, str) else value
        if text not in self.options():
            raise InputError(shown or self.name, value, self.allowed())
        return text

    def check(self, value):
        """``value`` as this input takes it (type converted, in range, one of the choices), or
        InputError (one line naming the parameter and what is allowed)."""
        name, kind = self.name, self.kind
        if kind == "faults":
            return check_faults(value)
        if kind == "sensor":
            return check_sensor(value)
        if kind == "names":
            if value is None:
                return []
            if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v.strip() for v in value):
                raise InputError(name, value, "a list of node names")
            return [v.strip() for v in value]
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(name, value, "a number")
            value = float(value)
            if not math.isfinite(value):
                raise InputError(name, value, "a finite number")
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise InputError(name, value, "an integer")
        elif kind is bool:
            if not isinstance(value, bool):
                raise InputError(name, value, "true or false")
        elif kind is str:
            if not isinstance(value, str):
                raise InputError(name, value, "a string")
            value = value.strip().lower()
        elif kind is list:
            if not isinstance(value, list) or not value:
                raise InputError(name, value, "a non-empty list of numbers")
            items = []
            for v in value:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                    raise InputError(name, value, "a non-empty list of finite numbers")
                items.append(float(v))
            value = items
        if self.choices is not None:
            return self.choice(value)
        if self.has_range:
            for v in (value if isinstance(value, list) else [value]):
                bad = ((v <= self.low if self.low_open else v < self.low)
                       or (v >= self.high if self.high_open else v > self.high))
                if bad:
                    raise InputError(name, value, self.range_text())
        return value


def _table(*entries) -> dict:
    return {e.name: e for e in entries}


def F(name, default, low=-INF, high=INF, lo_open=False, hi_open=False, unit="", description="", kind=float):
    """A numeric entry, written as its range reads: ``F("step_s", 1.0, 0, 3600, True)`` is (0, 3600]."""
    return Entry(name, kind, default, unit, low, high, lo_open, hi_open, None, description)


def C(name, default, choices, description=""):
    return Entry(name, str, default, "", choices=choices, description=description)


# --- a scenario file (scenario.py) ------------------------------------------------------------
SCENARIO = _table(
    # the planets are config/planets.yaml's (data.planet_names), given by the views that read it
    Entry("planet", str, None, description="target planet (Table 2)"),
    F("tether_length_m", 100000.0, 0.0, INF, True, True, "m", "nominal length L"),
    F("tether_mass_kg", 0.0, 0.0, MAX_MASS_KG, unit="kg", description="tether mass mt"),
    F("main_spacecraft_mass_kg", 8000.0, 0.0, MAX_MASS_KG, True, unit="kg", description="m1"),
    F("payload_mass_kg", 800.0, 0.0, MAX_MASS_KG, True, unit="kg", description="m2"),
    F("theta0_deg", None, -360.0, 360.0, unit="deg", description="initial in-plane angle"),
    F("theta_rate0_deg_s", 0.0, -10.0, 10.0, unit="deg/s", description="initial dθ/dt"),
    F("phi0_deg", 0.0, -90.0, 90.0, True, True, "deg", "initial out-of-plane angle"),
    F("phi_rate0_deg_s", 0.0, -10.0, 10.0, unit="deg/s", description="initial dφ/dt"),
    F("asymptote_margin_deg", 30.0, 0.0, 90.0, True, True, "deg", "f0 = margin - acos(-1/e) (Table 1)"),
    F("step_s", 1.0, 0.0, 3600.0, True, unit="s", description="integration step (simulation time)"),
    C("mode", "lockstep", MODES, "lockstep or free_run"),
    F("real_time_factor", 1.0, 0.0, 1e6, True, description="free_run: simulated s per wall s"),
    Entry("controller", bool, False, description="tension-controlled length (eq 43); false: rigid length"),
    C("controller_law", "eq43", tuple(LAWS), "the tension law the controller flies (core/laws.py)"),
    F("k1", 100.0, 0.0, 1e6, True, description="eq (43) length gain"),
    F("k2", 10.0, 0.0, 1e6, True, description="eq (43) length-rate gain"),
    F("tension_min_n", 1.0, 0.0, 1e9, True, unit="N", description="controller clamp, lower"),
    F("tension_max_n", 1.0e5, 0.0, 1e9, True, unit="N", description="controller clamp, upper"),
    F("length_profile", [1.0], 0.5, 2.0, kind=list,
      description="commanded l_c / L at nodes spread evenly over the flyby"),
    C("release_policy", "minimum_eccentricity", RELEASE_POLICIES, "when to cut the tether"),
    # the default is core/capture.py's DESIGN_MARGIN_ECCENTRICITY, filled in by scenario.py (the
    # one place the number is written)
    F("capture_eccentricity", None, 0.0, 1.0, True, True, description="capture threshold on e2"),
    F("release_true_anomaly_deg", 0.0, -180.0, 180.0, unit="deg", description="release_policy true_anomaly: where"),
    F("command_timeout_s", 2.0, 0.0, 3600.0, True, unit="s",
      description="lockstep: wall time to wait for a command before holding the last one"),
    F("max_stale_steps", 10, 0, 10**9, kind=int,
      description="consecutive steps on a held command before the watchdog faults"),
    C("gravity", "second-order", GRAVITY_MODELS,
      "eqs (13)-(15), or exact point-mass gravity with the centre of mass free (rigid or elastic, controller: false)"),
    C("tether_model", "rigid", TETHER_MODELS,
      "rigid (eqs 13-15), or elastic: T = EA (l/l0 - 1) + damping (core/elastic.py)"),
    F("young_modulus_pa", 100e9, 0.0, 1e13, True, unit="Pa", description="elastic: Young's modulus E"),
    F("damping_ratio", 1e-3, 0.0, 1.0, description="elastic: axial damping ratio"),
    C("tabulated_length", "stretched", TABULATED_LENGTHS,
      "elastic: tether_length_m is the settled (stretched) or the rest length"),
    C("elastic_start", "settled", ELASTIC_STARTS, "elastic: pre-stretched or slack start"),
    F("rtol", 1e-9, 1e-14, 1e-2, description="integrator relative tolerance"),
    F("atol", 1e-9, 1e-16, 1e-2, description="integrator absolute tolerance"),
    # the tension actuator between the law and the held tension (core/actuator.py), and the cutter:
    # the Monte Carlo's dispersions of the same names set these per sample
    F("tension_bias_n", 0.0, -1e9, 1e9, unit="N", description="actuator: bias added to the commanded tension"),
    F("tension_lag_s", 0.0, 0.0, 3600.0, unit="s", description="actuator: first-order lag time constant (0: none)"),
    F("tension_noise_n", 0.0, 0.0, 1e9, unit="N", description="actuator: standard deviation of the noise per step"),
    F("tension_saturation_n", 0.0, 0.0, 1e9, unit="N",
      description="actuator: the most tension it delivers (0: no limit beyond the law's clamp)"),
    F("release_time_s", 0.0, 0.0, 3600.0, unit="s",
      description="the cut this long after the release monitor's decision (whole steps)"),
    F("release_e2_noise", 0.0, 0.0, 1.0,
      description="the release monitor's e2 estimate: standard deviation of its noise per step (0: e2 itself)"),
    F("noise_seed", 1, 0, 2**63 - 1, kind=int,
      description="seed of the actuator's noise, the clock jitter and the release monitor's e2 estimate noise"),
    Entry("faults", "faults", "", description="faults injected into the run (docs/scenarios.md): a list of "
                                              "{kind, a trigger, its value}"),
    Entry("sensor", "sensor", "", description="the sensor model between the truth and the controller "
                                              "(docs/scenarios.md): a mapping of SENSOR's entries"),
)

# --- a scenario's ``faults:`` entries: the trigger (exactly one) and each kind's value ---------------
FAULT = _table(
    F("at_s", None, 0.0, 1e9, unit="s", description="trigger: from this simulation time"),
    F("tension_above_n", None, 0.0, 1e9, True, unit="N", description="trigger: the tension at the centre of mass above this"),
    F("tension_above_break_fraction", None, 0.0, 10.0, True,
      description="trigger: the tension above this fraction of the break load (sigma_ut A)"),
    F("bias_n", None, -1e9, 1e9, unit="N", description="tension_bias: the bias from the trigger on"),
    F("lag_s", None, 0.0, 3600.0, True, unit="s", description="tension_lag: the time constant from the trigger on"),
    F("saturation_n", None, 0.0, 1e9, True, unit="N", description="tension_saturation: the most tension delivered"),
    F("delay_s", None, 0.0, 3600.0, True, unit="s", description="release_delay: the cutter fires this long after the decision"),
    F("sigma_s", None, 0.0, 10.0, True, unit="s", description="clock_jitter: standard deviation of each step's wall-time jitter"),
)
# the value each kind needs (none: the kind alone says what breaks)
FAULT_VALUES = {"tension_bias": "bias_n", "tension_lag": "lag_s", "tension_saturation": "saturation_n",
                "release_delay": "delay_s", "clock_jitter": "sigma_s"}

# --- a scenario's ``sensor:`` mapping: what the controller reads instead of the truth --------------
SENSOR = _table(
    F("angle_noise_rad", 0.0, 0.0, 1.0, unit="rad", description="noise (standard deviation) of theta and phi"),
    F("angle_rate_noise_rad_s", 0.0, 0.0, 1.0, unit="rad/s", description="noise of theta and phi rates"),
    F("length_noise_m", 0.0, 0.0, 1e6, unit="m", description="noise of the length"),
    F("length_rate_noise_m_s", 0.0, 0.0, 1e3, unit="m/s", description="noise of the length rate"),
    F("angle_bias_rad", 0.0, -1.0, 1.0, unit="rad", description="bias of theta and phi"),
    F("length_bias_m", 0.0, -1e6, 1e6, unit="m", description="bias of the length"),
    F("delay_steps", 0, 0, 1000, kind=int, description="the controller reads the state of this many steps before"),
    F("drop_probability", 0.0, 0.0, 1.0, hi_open=True, description="the chance each measurement is lost"),
    F("seed", 1, 0, 2**63 - 1, kind=int, description="seed of the noise and the drops"),
)

# How a node takes part in a run (not the physics); in params files too.
RUN = _table(
    F("start_timeout_s", 30.0, 0.0, 86400.0, True, unit="s",
      description="wall time tether_dynamics waits for its participants before FAULT_START_TIMEOUT"),
    Entry("lockstep_participants", "names", ["release_monitor"],
          description="nodes whose StepAck (or ReleaseEvent) every lockstep step waits for; "
                      "relative names resolve in tether_dynamics' namespace"),
    F("min_state_subscribers", 0, 0, 10**6, kind=int,
      description="tether_state subscriptions (in all: probes, recorders too) to wait for before "
                  "step 0; the participants' and the controller's are waited for anyway"),
    Entry("start_paused", bool, False,
          description="tether_dynamics: hold PAUSED after step 0 (and at the end of the flyby) until a "
                      "simulation-control call says otherwise, as tether-capture run --paused"),
)

# --- a control case file (analysis/control.py); defaults written in the core are filled in there --
_S = SCENARIO
CASE = _table(
    _S["planet"],
    replace(_S["tether_length_m"], default=None),
    F("tether_line_density_kg_m", None, 0.0, INF, hi_open=True, unit="kg/m", description="tether mass per length"),
    _S["theta0_deg"],
    _S["theta_rate0_deg_s"],
    F("nodes", None, 2, INF, hi_open=True, kind=int, description="commanded-length nodes over the flyby"),
    F("k1", 100.0, 0.0, INF, True, True, description="eq (43) length gain"),
    F("k2", 10.0, 0.0, INF, True, True, description="eq (43) length-rate gain"),
    F("node_bounds", [0.9, 1.1], 0.0, INF, True, True, kind=list, description="[lower, upper] of l_c / L at a node"),
    replace(_S["capture_eccentricity"], description="capture threshold on e2 (the margin rule)"),
    F("design_margin", 2e-4, 0.0, 0.1, description="e2 aimed below the threshold by this"),
    F("length_cap_m", 0.0, 0.0, INF, hi_open=True, unit="m", description="cap on the length up to release (0: none)"),
    F("tension_floor_n", None, 0.0, 1e5, True, unit="N",
      description="least control tension up to release, and the slack threshold reported"),
    F("reel_power_cap_w", None, 0.0, 1e9, unit="W",
      description="cap on the reel power bound T_max x J up to release (0: none)"),
    C("optimizer", "dual_annealing", OPTIMIZERS, "the optimiser"),
    F("seed", 1, 0, 2**32 - 1, kind=int, description="the optimiser's seed"),
    F("max_evaluations", 20000, 1, INF, hi_open=True, kind=int, description="simulation budget"),
    F("time_limit_s", 300.0, 0.0, INF, True, True, "s", "wall-time budget"),
    F("target_reel_rate_m_s", 0.0, 0.0, INF, hi_open=True, unit="m/s", description="stop at this J (0: none)"),
    C("capture", "margin", CAPTURE_RULES_UNPROPAGATED, "core/capture.py: bound, margin (e2 < capture_eccentricity), stable"),
    F("hill_fraction", None, 0.0, 10.0, True, description="k of the stable rule: apoapsis <= k Hill radii"),
    C("gravity", "second-order", GRAVITY_MODELS,
      "eqs (13)-(15), or exact point-mass gravity on the reeled tether (core/exact_gravity.py)"),
)

# --- the top-level numbers of a dispersion file (analysis/montecarlo.py) --------------------------
DISPERSION = _table(
    F("reliability", None, 0.0, 1.0, True, True, description="the share of samples the design mass covers"),
    CASE["hill_fraction"],
    C("capture", "bound", CAPTURE_RULES_UNPROPAGATED, "core/capture.py: bound, margin, stable"),
    # a cost guard: each factor is a study of its own; more than a figure shows is work nobody means
    F("scale_study_factors", None, 0, 64, kind=int, description="how many factors a scale study has"),
)

# --- the numbers of a campaign file beside its dispersion-file keys (analysis/campaign) -------------
CAMPAIGN = _table(
    F("chunk", 5, 1, 10**6, kind=int, description="samples per chunk on disk (a rerun resumes by chunks)"),
    F("bags", 2, 0, 100, kind=int, description="the worst samples of each controller kept as bags"),
    F("max_bags", 10, 0, 1000, kind=int, description="bags of each controller in all (the worst, then failed ones)"),
    F("start_timeout_s", 60.0, 0.0, 3600.0, True, unit="s",
      description="wall time an outside controller has to appear in the graph, per sample"),
)

# --- options of the command line and arguments of the core and the analyses no file holds --------
ARGUMENTS = _table(
    C("capture", "margin", CAPTURE_RULES, "core/capture.py: bound, margin, stable, survives"),
    F("replay_rtol", 1e-9, 0.0, 1.0, description="replay: relative tolerance of the comparison"),
    F("replay_atol", 1e-12, 0.0, 1.0, description="replay: absolute tolerance of the comparison"),
    F("tether_density_kg_m3", None, 0.0, 1e5, True, unit="kg/m^3", description="tether material density"),
    F("diameter_mm", None, 0.0, 1e4, unit="mm", description="tether diameter"),
    F("domain_id", 0, 0, 232, kind=int, description="ROS_DOMAIN_ID"),
    F("foxglove", None, 0, 65535, kind=int, description="the Foxglove bridge's port"),
    F("line_density_kg_km", None, 0.0, 1e6, unit="kg/km", description="tether mass per length"),
    F("max_evaluations", None, 1, 1e7, kind=int, description="simulation budget"),
    F("mu_m3_s2", None, 0.0, 1e21, True, unit="m^3/s^2", description="the planet's gravitational parameter"),
    F("periapsis_km", None, 0.0, 1e10, True, unit="km", description="periapsis radius (and above the surface)"),
    F("phi_max_deg", None, 0.0, 89.0, unit="deg", description="the largest out-of-plane angle of a map"),
    F("phi_step_deg", None, 0.0, 90.0, True, unit="deg", description="a map's out-of-plane angle step"),
    F("rate_max_deg_s", 0.40, -10.0, 10.0, unit="deg/s", description="a grid's largest libration rate"),
    F("rate_min_deg_s", 0.0, -10.0, 10.0, unit="deg/s", description="a grid's smallest libration rate"),
    F("contour_rate_max_deg_s", 0.40, 0.0, 10.0, unit="deg/s", description="a contour map's largest rate"),
    F("rate_step_deg_s", None, 0.0, 10.0, True, unit="deg/s", description="a grid's libration rate step"),
    F("safety_factor", None, 1.0, 100.0, description="F of eq (30)"),
    F("trajectory_samples", None, 2, 1e7, kind=int, description="simulate: trajectory samples"),
    # the cost guards of the counts (a value beyond is work nobody means): the modules' MAX_*
    F("study_samples", None, 1, 10_000_000, kind=int, description="Monte Carlo samples"),
    F("orbits", None, 0.0, 1000.0, True, description="orbits of a three-body propagation"),
    F("orientations", None, 1, 360, kind=int, description="apse-line orientations of a three-body propagation"),
    F("segments", None, 0, 64, kind=int, description="lumped-mass chain segments (0: the rigid model)"),
    F("workers", None, 1, 256, kind=int, description="worker processes"),
    F("rate", 1.0, 0.0, 1e9, True, description="bag play: playback rate (simulated s per wall s)"),
    F("wait_s", None, 0.0, 3600.0, unit="s", description="bag play: wall time to wait for subscribers"),
    F("seed", 1, 0, 10**18 - 1, kind=int, description="a Monte Carlo's seed"),
    F("wait_subscribers", 0, 0, 1000, kind=int, description="bag play: subscribers to wait for"),
    F("tether_strength_pa", None, 0.0, 1e13, True, unit="Pa", description="sigma_ut"),
    F("elastic_tether_mass_kg", None, 0.0, MAX_MASS_KG, True, unit="kg", description="the elastic tether's mass"),
    F("theta_step_deg", None, 0.0, 360.0, True, unit="deg", description="a grid's in-plane angle step"),
    F("inclination_theta_step_deg", None, 0.0, 180.0, True, unit="deg", description="an inclination map's step"),
    F("v_inf_km_s", None, 0.0, 1e3, True, unit="km/s", description="hyperbolic excess speed"),
    F("sizing_tolerance", None, 1e-14, 1e-2, description="eqs (30)-(31) iteration's relative tolerance"),
    F("slack_ratio", 1.0, 0.5, 1.0, description="elastic slack start: l / l0"),
    F("hyperbolic_eccentricity", None, 1.0, INF, True, description="a hyperbola's eccentricity"),
    F("safety_factor_min", None, 1.0, INF, description="F >= 1"),
)


def _structured(name: str, value, want: type, allowed: str):
    """A ``faults:``/``sensor:`` value: as written (a list, a mapping) or as the nodes receive it, the
    same as JSON text (a ROS parameter holds no list of mappings); empty text or None: none."""
    if value is None or (isinstance(value, str) and not value.strip()):
        return want()
    if isinstance(value, str):
        import json
        try:
            value = json.loads(value)
        except ValueError:
            raise InputError(name, value, allowed) from None
    if not isinstance(value, want):
        raise InputError(name, value, allowed)
    return value


def check_faults(value) -> list:
    """A scenario's ``faults:``: a list of mappings, each a ``kind`` of FAULT_KINDS, exactly one
    trigger of FAULT_TRIGGERS and the kind's value (FAULT_VALUES), all in FAULT's ranges; or
    InputError naming the entry (``faults[1].at_s``) and what it allows."""
    items = _structured("faults", value, list, "a list of {kind, trigger, value} mappings")
    out = []
    for i, item in enumerate(items):
        where = f"faults[{i}]"
        if not isinstance(item, dict):
            raise InputError(where, item, "a mapping with kind and a trigger")
        kind = C(f"{where}.kind", None, FAULT_KINDS).check(item.get("kind"))
        checked = {"kind": kind}
        triggers = [t for t in FAULT_TRIGGERS if t in item]
        if len(triggers) != 1:
            raise InputError(where, item, "exactly one trigger: " + ", ".join(FAULT_TRIGGERS))
        wanted = FAULT_VALUES.get(kind)
        for key, v in item.items():
            if key == "kind":
                continue
            if key not in FAULT or (key not in FAULT_TRIGGERS and key != wanted):
                raise InputError(f"{where}.{key}", v, f"a trigger or {wanted}" if wanted else "a trigger")
            checked[key] = replace(FAULT[key], name=f"{where}.{key}").check(v)
        if wanted is not None and wanted not in checked:
            raise InputError(f"{where}.{wanted}", None, f"present ({kind} needs it)")
        out.append(checked)
    return out


def check_sensor(value) -> dict:
    """A scenario's ``sensor:``: a mapping of SENSOR's entries (defaults filled in), or {} (none)."""
    raw = _structured("sensor", value, dict, "a mapping of " + ", ".join(SENSOR))
    if not raw:
        return {}
    table = {f"sensor.{k}": replace(e, name=f"sensor.{k}") for k, e in SENSOR.items()}
    values = checked_values({f"sensor.{k}": v for k, v in raw.items()}, table, "sensor", "one of " + ", ".join(SENSOR))
    return {k.split(".", 1)[1]: v for k, v in values.items()}


def view(table: dict, **changes) -> dict:
    """``table`` with fields of some entries given by the module that holds them:
    ``view(SCENARIO, planet={"choices": data.planet_names})``."""
    out = dict(table)
    for name, fields in changes.items():
        out[name] = replace(table[name], **fields)
    return out


def check_solver(integrator: str, rtol, atol) -> None:
    """An integrator of the seam and tolerances in the scenario's ranges, or InputError."""
    if integrator not in INTEGRATORS:
        raise InputError("integrator", integrator, " or ".join(INTEGRATORS))
    SCENARIO["rtol"].within(rtol)
    SCENARIO["atol"].within(atol)


def checked_values(params, schema: dict, what: str = "ros__parameters",
                   known: str = "a known parameter (see docs/scenarios.md)") -> dict:
    """The one input-schema mechanism (scenario files, control cases): every entry of ``schema``
    checked (``Entry.check``), defaults filled in; a name not in ``schema`` is refused with ``known``."""
    if not isinstance(params, dict):
        raise InputError(what, type(params).__name__, "a mapping of parameter: value")
    for name in params:
        if name not in schema:
            raise InputError(str(name), params[name], known)
    values = {}
    for name, entry in schema.items():
        default = entry.default
        if name in params:
            values[name] = entry.check(params[name])
        elif default is None:
            raise InputError(name, None, "present (required)")
        elif entry.kind in ("faults", "sensor"):
            values[name] = entry.check(default)         # none: [] and {}
        else:
            values[name] = list(default) if isinstance(default, list) else default
    return values
