"""What every command of the ``tether-capture`` command line shares: exit statuses, the strict
argument parser, the one-JSON-object output, signals, and the option groups several commands take.

Imports only the standard library at load time (``tether-capture --help`` starts fast); the core and
analyses are imported inside the functions that need them.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import sys

EXIT_OK = 0
EXIT_FAILED = 1        # the run worked but its goal was not met (e.g. no capture)
EXIT_BAD_INPUT = 2
EXIT_NOT_STARTED = 3   # run: the node suite's participants did not all appear (FAULT_START_TIMEOUT)
EXIT_INTERRUPTED = 130

from ..core import schema  # noqa: E402  (every range and choice; imports nothing heavy)
from ..core.schema import DEFAULT_INTEGRATOR, INTEGRATORS  # noqa: E402,F401  (the one list of integrators)


class UsageError(Exception):
    pass


class Interrupted(BaseException):
    """SIGTERM (or SIGINT) while a command without its own stop handling runs."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


# Numbers typed on the command line: ASCII digits only (float("٩٥") would be 95.0), bounded
# length (5000 digits is not a number anybody means), nan/inf let through to be refused by
# the parameter's own check, which names its range.
_FLOAT_TEXT = re.compile(r"[+-]?(?:(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d{1,4})?|nan|inf|infinity)",
                         re.ASCII | re.IGNORECASE)
_INT_TEXT = re.compile(r"[+-]?\d{1,18}", re.ASCII)
MAX_NUMBER_CHARS = 64


def strict_number(text: str, kind):
    if len(text) > MAX_NUMBER_CHARS:
        raise ValueError(f"a number of at most {MAX_NUMBER_CHARS} characters")
    if kind is int:
        if not _INT_TEXT.fullmatch(text):
            raise ValueError("an integer (ASCII digits, at most 18)")
        return int(text)
    if not _FLOAT_TEXT.fullmatch(text):
        raise ValueError("a decimal number (ASCII digits)")
    return float(text)


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit status 2, and numbers are strict."""

    def error(self, message):
        raise UsageError(message)

    def _get_value(self, action, arg_string):
        if action.type in (float, int):
            from ..core.errors import short_repr
            try:
                value = strict_number(arg_string, action.type)
            except ValueError as exc:
                raise argparse.ArgumentError(action, f"invalid value {short_repr(arg_string)}: allowed {exc}") from None
            # in its declared range, checked here: before the command runs at all (no progress
            # bar, directory or file comes first), whatever else the command line lacks
            check_option_range(tuple(self.prog.split()[1:]), action.dest, action.type, value)
            return value
        return super()._get_value(action, arg_string)


# The declared range of every numeric option of the command line, checked as the option is parsed
# (``Parser``), before the command does anything: no progress bar, directory or file comes first.
# A view of core/schema.py: keyed by the option's dest, or (command words..., dest) where one command
# gives it another range, each option names its entry,
#   (table, entry, scale, shown): core/schema.py's ``table`` (SCENARIO, CASE, ARGUMENTS) ``[entry]``,
#   in the option's unit (the option's value times ``scale`` is the entry's), shown as ``shown``.
# A numeric option without an entry is a test failure (test_cli.py generates its cases here).
_KM = 1e3
OPTION_RANGES = {
    "atol": ("SCENARIO", "atol", 1.0, "atol"),
    "rtol": ("SCENARIO", "rtol", 1.0, "rtol"),
    ("replay", "atol"): ("ARGUMENTS", "replay_atol", 1.0, "atol"),
    ("replay", "rtol"): ("ARGUMENTS", "replay_rtol", 1.0, "rtol"),
    "damping_ratio": ("SCENARIO", "damping_ratio", 1.0, "damping_ratio"),
    "density_kg_m3": ("ARGUMENTS", "tether_density_kg_m3", 1.0, "tether_density_kg_m3"),
    "diameter_mm": ("ARGUMENTS", "diameter_mm", 1.0, "diameter_mm"),
    "domain_id": ("ARGUMENTS", "domain_id", 1.0, "domain_id"),
    "foxglove": ("ARGUMENTS", "foxglove", 1.0, "foxglove"),
    "hill_fraction": ("CASE", "hill_fraction", 1.0, "hill_fraction"),
    "length_cap_km": ("CASE", "length_cap_m", _KM, "length_cap_km"),
    "length_km": ("SCENARIO", "tether_length_m", _KM, "length_km"),
    "line_density_kg_km": ("ARGUMENTS", "line_density_kg_km", 1.0, "line_density_kg_km"),
    "main_mass_kg": ("SCENARIO", "main_spacecraft_mass_kg", 1.0, "main_mass_kg"),
    "payload_mass_kg": ("SCENARIO", "payload_mass_kg", 1.0, "payload_mass_kg"),
    "max_evaluations": ("ARGUMENTS", "max_evaluations", 1.0, "max_evaluations"),
    "mu_m3_s2": ("ARGUMENTS", "mu_m3_s2", 1.0, "mu_m3_s2"),
    "orbits": ("ARGUMENTS", "orbits", 1.0, "orbits"),
    "orientations": ("ARGUMENTS", "orientations", 1.0, "orientations"),
    "periapsis_km": ("ARGUMENTS", "periapsis_km", 1.0, "periapsis_km"),   # and above the planet's surface
    "phi0_deg": ("SCENARIO", "phi0_deg", 1.0, "phi0_deg"),
    "phi_rate0_deg_s": ("SCENARIO", "phi_rate0_deg_s", 1.0, "phi_rate0_deg_s"),
    "phi_max_deg": ("ARGUMENTS", "phi_max_deg", 1.0, "phi_max_deg"),
    "phi_step_deg": ("ARGUMENTS", "phi_step_deg", 1.0, "phi_step_deg"),
    "rate0_deg_s": ("SCENARIO", "theta_rate0_deg_s", 1.0, "rate0_deg_s"),
    "rate_max_deg_s": ("ARGUMENTS", "rate_max_deg_s", 1.0, "rate_max_deg_s"),
    ("map", "contour", "rate_max_deg_s"): ("ARGUMENTS", "contour_rate_max_deg_s", 1.0, "rate_max_deg_s"),
    "rate_min_deg_s": ("ARGUMENTS", "rate_min_deg_s", 1.0, "rate_min_deg_s"),
    "rate_step_deg_s": ("ARGUMENTS", "rate_step_deg_s", 1.0, "rate_step_deg_s"),
    "real_time_factor": ("SCENARIO", "real_time_factor", 1.0, "real_time_factor"),
    "safety_factor": ("ARGUMENTS", "safety_factor", 1.0, "safety_factor"),
    ("simulate", "samples"): ("ARGUMENTS", "trajectory_samples", 1.0, "samples"),
    ("montecarlo", "samples"): ("ARGUMENTS", "study_samples", 1.0, "samples"),
    ("montecarlo", "seed"): ("ARGUMENTS", "seed", 1.0, "seed"),
    ("campaign", "samples"): ("ARGUMENTS", "study_samples", 1.0, "samples"),
    ("campaign", "seed"): ("ARGUMENTS", "seed", 1.0, "seed"),
    ("campaign", "bags"): ("CAMPAIGN", "bags", 1.0, "bags"),
    ("optimize-control", "seed"): ("CASE", "seed", 1.0, "seed"),
    "segments": ("ARGUMENTS", "segments", 1.0, "segments"),
    "replay_segments": ("ARGUMENTS", "segments", 1.0, "replay_segments"),
    "step_s": ("SCENARIO", "step_s", 1.0, "step_s"),
    "survival_orbits": ("ARGUMENTS", "orbits", 1.0, "survival_orbits"),
    ("optimize-control", "tension_floor_n"): ("CASE", "tension_floor_n", 1.0, "tension_floor_n"),
    ("optimize-control", "reel_power_cap_w"): ("CASE", "reel_power_cap_w", 1.0, "reel_power_cap_w"),
    ("bag", "play", "rate"): ("ARGUMENTS", "rate", 1.0, "rate"),
    ("bag", "play", "wait_subscribers"): ("ARGUMENTS", "wait_subscribers", 1.0, "wait_subscribers"),
    ("bag", "play", "wait_s"): ("ARGUMENTS", "wait_s", 1.0, "wait_s"),
    "strength_pa": ("ARGUMENTS", "tether_strength_pa", 1.0, "tether_strength_pa"),
    "tether_mass_kg": ("SCENARIO", "tether_mass_kg", 1.0, "tether_mass_kg"),
    ("elastic", "tether_mass_kg"): ("ARGUMENTS", "elastic_tether_mass_kg", 1.0, "tether_mass_kg"),
    "theta0_deg": ("SCENARIO", "theta0_deg", 1.0, "theta0_deg"),
    "theta_step_deg": ("ARGUMENTS", "theta_step_deg", 1.0, "theta_step_deg"),
    ("map", "inclination", "theta_step_deg"): ("ARGUMENTS", "inclination_theta_step_deg", 1.0, "theta_step_deg"),
    "v_inf_km_s": ("ARGUMENTS", "v_inf_km_s", 1.0, "v_inf_km_s (a flyby needs a hyperbolic arrival)"),
    "workers": ("ARGUMENTS", "workers", 1.0, "workers"),
    "young_gpa": ("SCENARIO", "young_modulus_pa", 1e9, "young_gpa"),
}


def option_entry(words, dest):
    """(core/schema.py entry, scale, shown) of option ``dest`` of the command ``words`` (a tuple of
    command words); None when none is declared."""
    for n in range(len(words), -1, -1):
        ref = OPTION_RANGES.get(tuple(words[:n]) + (dest,) if n else dest)
        if ref is not None:
            table, name, scale, shown = ref
            return getattr(schema, table)[name], scale, shown
    return None


def option_range(words, dest):
    """(parameter shown, low, high, low_open, high_open) of option ``dest`` of the command ``words``,
    in the option's unit; None when none is declared."""
    found = option_entry(words, dest)
    if found is None:
        return None
    entry, scale, shown = found
    return (shown, entry.low / scale, entry.high / scale, entry.low_open, entry.high_open)


def check_option_range(words, dest, kind, value) -> None:
    """The value of option ``dest`` of the command ``words`` in its declared range (InputError naming
    the parameter); an option without one is passed (test_cli.py fails on it)."""
    found = option_entry(words, dest)
    if found is None:
        return
    entry, scale, shown = found
    if kind is int:
        from ..core import errors
        errors.integer_at_least(shown, value, int(math.ceil(entry.low / scale)))
    entry.within(value, shown, scale)


def json_safe(obj):
    """JSON has no NaN or infinity: such a number (a bag's claim, a failed run) becomes a string."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else str(obj)
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def emit(args, obj, text):
    if getattr(args, "json", False):
        print(json.dumps(json_safe(obj), allow_nan=False))
    else:
        print(text)


def jsonable(v):
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return v


MAX_ERROR_CHARS = 299


def fail(message: str, status: int, want_json: bool, **extra) -> int:
    """The one line on stderr (and with --json the one JSON object on stdout) of a failure."""
    from ..core.errors import shorten
    line = shorten(message, MAX_ERROR_CHARS)
    if want_json:
        obj = {"error": line, "exit_status": status}
        obj.update(extra)
        print(json.dumps(obj, allow_nan=False), flush=True)
    print(line, file=sys.stderr, flush=True)
    return status


class StopOnSignal:
    """SIGINT/SIGTERM stop the run between steps; outputs are then closed properly."""

    def __init__(self):
        import signal
        self.signum = None
        self._saved = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._saved[sig] = signal.signal(sig, self._handle)
            except ValueError:   # not the main thread
                pass

    def _handle(self, signum, _frame):
        self.signum = signum

    def __call__(self):
        return self.signum is not None

    def restore(self):
        import signal
        for sig, handler in self._saved.items():
            signal.signal(sig, handler)


def set_domain_id(domain_id):
    """ROS_DOMAIN_ID for this command's suite runs (in range: OPTION_RANGES), set before anything starts rclpy."""
    os.environ["ROS_DOMAIN_ID"] = str(int(domain_id))


def add_capture_args(ap, default="margin",
                     help="capture rule: e2 < 1, e2 < 0.995 (default, eq 38), bound with apoapsis <= k Hill "
                          "radii, or bound and surviving the Sun's tide (three-body propagation)",
                     rules=schema.CAPTURE_RULES):
    """--capture bound|margin|stable|survives, the stable rule's k and the survives rule's orbits
    (core/capture.py)."""
    ap.add_argument("--capture", choices=rules, default=default, help=help)
    ap.add_argument("--hill-fraction", type=float, default=None,
                    help="k of --capture stable (default 0.5, prograde stability, Hamilton & Burns 1991)")
    if "survives" in rules:
        ap.add_argument("--survival-orbits", type=float, default=None,
                        help="orbits of the released payload --capture survives propagates in the Sun-planet "
                             "three-body problem, over 12 apse-line orientations (default 10)")


def checked_hill_fraction(value: float) -> float:
    """--hill-fraction, in its range (OPTION_RANGES: a control case file's, (0, 10] Hill radii)."""
    entry, scale, shown = option_entry((), "hill_fraction")
    return entry.within(value, shown, scale)


def capture_rule(args):
    """(criterion, k) from --capture/--hill-fraction, k validated."""
    from ..core.capture import STABLE_HILL_FRACTION
    k = STABLE_HILL_FRACTION if args.hill_fraction is None else checked_hill_fraction(args.hill_fraction)
    return args.capture, k


def hill_fields(planet: str, apoapsis_m) -> dict:
    """The payload's apoapsis against the planet's Hill radius, for every output."""
    from .. import data
    from ..analysis.search import apoapsis_hill_json
    hill = data.hill_radius(planet)
    apo = math.inf if apoapsis_m is None else float(apoapsis_m)
    return {"hill_radius_m": hill, "apoapsis_m": apo if math.isfinite(apo) else None,
            "apoapsis_hill": apoapsis_hill_json(apo, hill)}


def hill_text(h: dict) -> str:
    if h["apoapsis_hill"] is None:
        return f"payload unbound (Hill radius {h['hill_radius_m'] / 1e9:.3f} million km)"
    return (f"payload apoapsis {h['apoapsis_m'] / 1e9:.3f} million km = {h['apoapsis_hill']:.3f} Hill radii "
            f"(r_H {h['hill_radius_m'] / 1e9:.3f} million km)")


def survival_orbits(args) -> float:
    """--survival-orbits (in its OPTION_RANGES range already), or the three-body default."""
    from ..core.threebody import DEFAULT_ORBITS
    n = getattr(args, "survival_orbits", None)
    return DEFAULT_ORBITS if n is None else n


def verdict(args, e2, hill: dict, validity=None, payload: dict | None = None):
    """core.capture.judge's Verdict of a run (``validity``: core.capture.Validity) under --capture;
    ``payload``: the released payload's elements (body_elements), which --capture survives propagates
    (only when the run is valid and the orbit bound: nothing else can survive)."""
    from ..core.capture import is_bound, judge, violation
    crit, k = capture_rule(args)
    q = math.inf if hill["apoapsis_hill"] is None else hill["apoapsis_hill"]
    survival = None
    if crit == "survives" and payload is not None and is_bound(e2) and (validity is None or violation(validity) is None):
        from ..analysis.beyond import survival_for
        survival = survival_for(args.planet.lower(), payload, survival_orbits(args))
    return judge(crit, e2, validity, q, k, survival=survival)


def verdict_status(v) -> int:
    """The exit status of a run's Verdict: EXIT_FAILED when the run left the model's validity."""
    return EXIT_OK if v.valid else EXIT_FAILED


def orbit_lines(release: dict, indent: str) -> list:
    """One line per body of a release summary's orbits (payload, main)."""
    lines = []
    for name in ("payload", "main"):
        b = release[name]
        apo = "unbound" if b["apoapsis_m"] is None else f"apoapsis {b['apoapsis_m'] / 1e3:,.0f} km"
        lines.append(f"{indent}{name:8s} e = {b['e']:.6f}, a = {b['a_m'] / 1e3:,.1f} km, i = {b['i_deg']:.4f} deg, "
                     f"periapsis {b['periapsis_m'] / 1e3:,.1f} km, {apo}")
    return lines


def add_grid_args(ap):
    ap.add_argument("--theta-step-deg", type=float, default=5.0)
    ap.add_argument("--rate-step-deg-s", type=float, default=0.01)
    ap.add_argument("--rate-max-deg-s", type=float, default=0.40)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address")
    ap.add_argument("--out", default=None)
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--json", action="store_true")
    add_gravity_arg(ap)
    add_integrator_arg(ap)


def grid_kw(args):
    return {"theta_step_deg": args.theta_step_deg, "rate_step_deg_s": args.rate_step_deg_s,
            "rate_max_deg_s": args.rate_max_deg_s, "gravity": args.gravity, "integrator": args.integrator}


def with_search_errors(fn, args=None):
    from ..analysis import search as S
    stop = StopOnSignal()
    try:
        return fn(stop)
    except S.SearchInterrupted as exc:
        status = fail(f"tether-capture: stopped: {exc}; run the same command again to resume",
                       128 + (stop.signum or signal.SIGINT), bool(getattr(args, "json", False)), interrupted=True)
        if args is not None:
            args.interrupted_status = status
        return None
    finally:
        stop.restore()


def add_flyby_args(ap, rate_required=True):
    ap.add_argument("--planet", required=True, help="venus, earth, mars, jupiter, saturn, uranus, neptune")
    ap.add_argument("--theta0-deg", type=float, required=True, help="initial in-plane libration angle")
    ap.add_argument("--rate0-deg-s", type=float, required=rate_required, default=0.0,
                    help="initial in-plane libration rate dθ/dt (relative to the local vertical)")
    ap.add_argument("--length-km", type=float, default=None, help="tether length (default: Table 1, 100 km)")
    ap.add_argument("--phi0-deg", type=float, default=0.0, help="initial out-of-plane angle, (-90, 90)")
    ap.add_argument("--phi-rate0-deg-s", type=float, default=0.0, help="initial out-of-plane rate")
    ap.add_argument("--main-mass-kg", type=float, default=None, help="m1 (default: Table 1, 8000 kg)")
    ap.add_argument("--payload-mass-kg", type=float, default=None, help="m2 (default: Table 1, 800 kg)")
    ap.add_argument("--strength-pa", type=float, default=None, help="sigma_ut (default 4 GPa)")
    ap.add_argument("--density-kg-m3", type=float, default=None, help="rho (default 970 kg/m^3)")
    ap.add_argument("--safety-factor", type=float, default=None, help="F >= 1 (default 1.5)")
    ap.add_argument("--v-inf-km-s", type=float, default=None, help="override Table 2's v_inf")
    ap.add_argument("--periapsis-km", type=float, default=None, help="override Table 2's r_p")
    ap.add_argument("--mu-m3-s2", type=float, default=None, help="override Table 2's mu")
    add_integrator_arg(ap)
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--atol", type=float, default=1e-9)
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_capture_args(ap)
    add_gravity_arg(ap)


def add_integrator_arg(ap):
    """--integrator: the solver behind the seam (core/ode.py) by its name, every integrating command's."""
    ap.add_argument("--integrator", choices=INTEGRATORS, default=DEFAULT_INTEGRATOR,
                    help="the ODE solver, by its name in tether_capture/integrators.py (default %(default)s)")


def add_gravity_arg(ap):
    ap.add_argument("--gravity", choices=schema.GRAVITY_MODELS, default=schema.SCENARIO["gravity"].default,
                    help="eqs (13)-(15) (default) or exact point-mass gravity with the centre of mass free "
                         "(core/exact_gravity.py, rigid tether only)")


def flyby_from_args(args):
    """The Flyby that --planet/--theta0-deg/... describe (Table 1 for the rest). Every number is in
    its OPTION_RANGES range already (check_option_ranges); the periapsis is also above the planet, and
    the arrival a flyby (core.capture.check_flyby)."""
    from dataclasses import replace

    from .. import data
    from ..core import Arrival, Material, schema
    from ..core.capture import check_flyby

    ps = data.paper_system()
    arrival = data.arrival(args.planet)
    if args.v_inf_km_s is not None or args.periapsis_km is not None or args.mu_m3_s2 is not None:
        arrival = Arrival(
            arrival.mu if args.mu_m3_s2 is None else args.mu_m3_s2,
            arrival.v_infinity if args.v_inf_km_s is None else args.v_inf_km_s * 1e3,
            arrival.periapsis_radius if args.periapsis_km is None else schema.ARGUMENTS["periapsis_km"].within(
                args.periapsis_km, low=data.planet_radius(args.planet) / 1e3) * 1e3)
    material = Material(
        ps.material.strength if args.strength_pa is None else args.strength_pa,
        ps.material.density if args.density_kg_m3 is None else args.density_kg_m3,
        ps.material.safety_factor if args.safety_factor is None else args.safety_factor)
    ps = replace(ps, material=material,
                 main_mass=ps.main_mass if args.main_mass_kg is None else args.main_mass_kg,
                 payload_mass=ps.payload_mass if args.payload_mass_kg is None else args.payload_mass_kg)
    length = ps.length if args.length_km is None else args.length_km * 1e3
    check_flyby(data.heliocentric(args.planet), arrival.mu, arrival.v_infinity, arrival.periapsis_radius, length,
                ("periapsis_km", "v_inf_km_s", "length_km"), 1e3)
    ic = (math.radians(args.theta0_deg), math.radians(args.rate0_deg_s), math.radians(args.phi0_deg),
          math.radians(args.phi_rate0_deg_s))
    return data.paper_flyby(args.planet, *ic, system=ps.system(length), arrival_conditions=arrival), ps, arrival


def exact_dict(r) -> dict:
    return {"gravity": r.gravity, "diameter_mm": r.diameter * 1e3 if math.isfinite(r.diameter) else None,
            "tether_mass_kg": r.tether_mass,
            "e2_min": r.e2_min, "f_at_e2_min_deg": math.degrees(r.f_at_e2_min), "tension_max_n": r.tension_max,
            "f_at_tension_max_deg": math.degrees(r.f_at_tension_max), "tension_min_n": r.tension_min,
            "iterations": r.iterations, "converged": r.converged, "rhs_evaluations": r.rhs_evaluations,
            "wall_s": r.wall_s}
