"""Monte Carlo dispersions and robust sizing, locally or on a Dask cluster.

A dispersion file (YAML) names a base case and distributions of the errors a
mission meets: the arrival (v_inf, periapsis radius), the tether's initial
state (theta0, its rate, phi0, its rate), the release time (and, on the stepped
closed loop, noise on the release monitor's e2 estimate), the tension actuator
(bias, noise, first-order lag; controlled cases) and the material strength.
Every sample is one flyby through the core; the statistics are the capture
probability (bound orbit, e2 < 1, with its 95 % Wilson interval), the design
margin fraction (e2 < 0.995), quantiles of e2 and of the peak tension, and the
tether mass that holds the peak tension in a given fraction of the samples.

Two evaluation paths, both on the compiled integrator:
- rigid length (a Table 3 point, or a scenario without controller): one
  continuous trajectory per sample (with a fixed length the libration does not
  depend on the tether mass, so that one trajectory serves the sizing too,
  ``core.size_tether``); the release is at the minimum of e2 plus the release
  time error, read on the dense output.
- controlled (a scenario with ``controller: true`` and its commanded-length
  profile): the sampled closed loop the node suite runs (``core.stepper``):
  eq (43) evaluated at every step, the tension held over the step, here passed
  through the actuator model (bias, first-order lag, white noise) in a compiled
  loop; the release monitor of ``core.release`` decides the cut on the
  (possibly noisy) e2 samples. With no dispersion it is ``incore.run_in_core``
  step for step.

Reproducible: sample i draws from ``SeedSequence(seed, spawn_key=(i, stream))``
(the children ``SeedSequence(seed).spawn`` would give), so the result of a
sample does not depend on where, with what else, or in which order it ran.
Chunks of samples go through ``analysis.search.run_chunks`` (finished chunks on
disk, a rerun resumes).
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numba import njit
from scipy.special import ndtr, ndtri

from .. import data
from ..core import (Arrival, Flyby, InitialConditions, InputError, IntegrationError, Material, TetherSystem,
                    errors, size_tether, summarize)
from ..core import dop853, kernels as K, schema
from ..core.flyby import body_elements, elements_of, run_validity, validity
from ..core.capture import (BOUND_ECCENTRICITY, DESIGN_MARGIN_ECCENTRICITY, STABLE_HILL_FRACTION,
                            check_flyby, is_bound, is_captured, meets_design_margin,
                            violation)
from ..core.conic import true_anomaly_at
from ..core.hill import apoapsis_over_hill

Z95 = 1.959963984540054          # two-sided 95 % normal quantile (Wilson score interval)
DEFAULT_RELIABILITY = 0.997
MAX_SAMPLES = schema.ARGUMENTS["study_samples"].high   # core/schema.py
INTERVAL_METHOD = "wilson"

# The dispersible parameters, in a fixed order: parameter j of sample i always takes the
# j-th uniform of that sample's stream, whichever others are dispersed (common random numbers).
#   name: (unit conversion to SI, base-value key or None (base 0), applies to: "all" | "controlled",
#          kind: "scalar" | "process" (a per-step white noise, only a sigma))
PARAMETERS = {
    "v_inf_km_s": (1e3, "v_inf_m_s", "all", "scalar"),
    "periapsis_km": (1e3, "periapsis_m", "all", "scalar"),
    "theta0_deg": (math.pi / 180.0, "theta0", "all", "scalar"),
    "theta_rate0_deg_s": (math.pi / 180.0, "theta_rate0", "all", "scalar"),
    "phi0_deg": (math.pi / 180.0, "phi0", "all", "scalar"),
    "phi_rate0_deg_s": (math.pi / 180.0, "phi_rate0", "all", "scalar"),
    "release_time_s": (1.0, None, "all", "scalar"),
    "strength_pa": (1.0, "strength_pa", "all", "scalar"),
    "tension_bias_n": (1.0, None, "controlled", "scalar"),
    "tension_lag_s": (1.0, None, "controlled", "scalar"),
    "tension_noise_n": (1.0, None, "controlled", "process"),
    "release_e2_noise": (1.0, None, "controlled", "process"),
}
SCALARS = [k for k, v in PARAMETERS.items() if v[3] == "scalar"]
STREAM_SCALARS, STREAM_TENSION_NOISE, STREAM_E2_NOISE = 0, 1, 2

# per-sample outcome codes
OK = 0
FAIL_INVALID = 1        # a dispersed value outside the model's range (e.g. |phi0| >= 90 deg)
FAIL_INTEGRATION = 2    # the integrator could not reach the end
FAIL_SLACK = 3          # controlled: the delivered tension reached <= 0 before the release
FAIL_NO_RELEASE = 4     # controlled: the release monitor never fired
FAIL_SPHERE = 5         # the flyby starts outside the sphere of influence (core.capture.violation)
FAIL_CLEARANCE = 6      # the tether can reach below the surface plus the atmosphere margin
FAIL_IMPACT = 7         # the released payload's orbit has its periapsis below that
REASONS = {FAIL_INVALID: "dispersed value outside the model's range", FAIL_INTEGRATION: "integration failed",
           FAIL_SLACK: "slack tether before the release (tension < 0)",
           FAIL_NO_RELEASE: "no release (the monitor's e2 never met the release policy)",
           FAIL_SPHERE: "the flyby starts outside the sphere of influence",
           FAIL_CLEARANCE: "the tether reaches below surface + atmosphere margin",
           FAIL_IMPACT: "the payload's orbit impacts (periapsis below surface + margin)"}
# core.capture.VALIDITY_CONDITIONS -> the outcome of a sample whose run violates it
INVALID_OUTCOMES = {"sphere": FAIL_SPHERE, "clearance": FAIL_CLEARANCE, "slack": FAIL_SLACK, "impact": FAIL_IMPACT}

FIELDS = ("sample", "outcome", "e2_release", "e2_min", "f_release_deg", "tension_max_n", "tension_min_n",
          "required_mass_kg", "length_max_m", "apoapsis_m") + tuple(f"x_{k}" for k in PARAMETERS)

TOP_KEYS = {"base", "dispersions", "samples", "seed", "reliability", "chunk", "scale_study", "capture",
            "hill_fraction"}
BASE_POINT_KEYS = {"planet", "theta0_deg", "theta_rate0_deg_s", "phi0_deg", "phi_rate0_deg_s", "length_km",
                   "tether_mass_kg"}
BASE_SCENARIO_KEYS = {"scenario", "length_profile", "tether_mass_kg", "step_s"}
DIST_KEYS = {"dist", "sigma", "mean", "range", "limits"}


# --- the dispersion file ----------------------------------------------------------------------
@dataclass(frozen=True)
class Distribution:
    """normal(mean, sigma) truncated to limits, or uniform over range; in the file's units."""

    kind: str
    center: float
    sigma: float = 0.0
    low: float = -math.inf     # truncation (normal) or the range (uniform)
    high: float = math.inf

    def draw(self, u: float, scale: float = 1.0) -> float:
        """The value for the uniform variate ``u``; ``scale`` stretches it about the centre."""
        if self.kind == "uniform":
            x = self.low + u * (self.high - self.low)
        elif self.sigma == 0.0:
            x = self.center
        else:
            a = ndtr((self.low - self.center) / self.sigma) if math.isfinite(self.low) else 0.0
            b = ndtr((self.high - self.center) / self.sigma) if math.isfinite(self.high) else 1.0
            x = self.center + self.sigma * float(ndtri(a + u * (b - a)))
        return x if scale == 1.0 else self.center + scale * (x - self.center)

    def as_dict(self) -> dict:
        d = {"dist": self.kind, "center": self.center}
        if self.kind == "normal":
            d.update(sigma=self.sigma, limits=[_num(self.low), _num(self.high)])
        else:
            d["range"] = [self.low, self.high]
        return d


def _num(x):
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class Study:
    """A validated dispersion file: the base case, the distributions, the run's settings."""

    base: dict                        # resolved, plain numbers (SI) and the scenario values
    dispersions: dict                 # name -> Distribution
    samples: int
    seed: int
    reliability: float
    chunk: int
    scale_factors: tuple
    scale_samples: int
    source: str = "<dict>"
    capture: str = "bound"            # the rule of captured_fraction (core/capture.py); not in the chunks
    hill_fraction: float = STABLE_HILL_FRACTION

    @property
    def controlled(self) -> bool:
        return self.base["kind"] == "controlled"

    def manifest(self) -> dict:
        """What the chunks on disk depend on (not the sample count: a rerun with more samples reuses them)."""
        return {"base": self.base, "dispersions": {k: d.as_dict() for k, d in self.dispersions.items()},
                "seed": self.seed, "chunk": self.chunk, "format": 2}


def _dist(name: str, raw) -> Distribution:
    if not isinstance(raw, dict):
        raise InputError(f"dispersions.{name}", raw, "a mapping with dist: normal (sigma) or uniform (range)")
    for k in raw:
        if k not in DIST_KEYS:
            raise InputError(f"dispersions.{name}.{k}", raw[k], "one of " + ", ".join(sorted(DIST_KEYS)))
    kind = raw.get("dist", "normal" if "sigma" in raw else "uniform" if "range" in raw else None)
    process = PARAMETERS[name][3] == "process"
    if kind == "normal":
        if "range" in raw:
            raise InputError(f"dispersions.{name}.range", raw["range"], "absent for dist: normal (use limits)")
        sigma = errors.non_negative(f"dispersions.{name}.sigma", raw.get("sigma"))
        center = 0.0 if process else errors.finite(f"dispersions.{name}.mean", raw.get("mean", math.nan)) \
            if "mean" in raw else math.nan          # nan: the base value, filled in later
        if process and "mean" in raw:
            raise InputError(f"dispersions.{name}.mean", raw["mean"], "absent (a zero-mean white noise)")
        lo, hi = -math.inf, math.inf
        if "limits" in raw:
            if process:
                raise InputError(f"dispersions.{name}.limits", raw["limits"], "absent (a white noise)")
            lim = raw["limits"]
            if not isinstance(lim, list) or len(lim) != 2:
                raise InputError(f"dispersions.{name}.limits", lim, "[lower, upper] (null for none)")
            lo = -math.inf if lim[0] is None else errors.finite(f"dispersions.{name}.limits", lim[0])
            hi = math.inf if lim[1] is None else errors.finite(f"dispersions.{name}.limits", lim[1])
            if not lo < hi:
                raise InputError(f"dispersions.{name}.limits", lim, "lower < upper")
        return Distribution("normal", center, sigma, lo, hi)
    if kind == "uniform":
        if process:
            raise InputError(f"dispersions.{name}.dist", kind, "normal (a white noise has a sigma)")
        rng = raw.get("range")
        if not isinstance(rng, list) or len(rng) != 2:
            raise InputError(f"dispersions.{name}.range", rng, "[lower, upper]")
        lo = errors.finite(f"dispersions.{name}.range", rng[0])
        hi = errors.finite(f"dispersions.{name}.range", rng[1])
        if not lo <= hi:
            raise InputError(f"dispersions.{name}.range", rng, "lower <= upper")
        for k in ("sigma", "mean", "limits"):
            if k in raw:
                raise InputError(f"dispersions.{name}.{k}", raw[k], "absent for dist: uniform (use range)")
        return Distribution("uniform", 0.5 * (lo + hi), 0.0, lo, hi)
    raise InputError(f"dispersions.{name}.dist", raw.get("dist"), "normal or uniform")


def _resolve_base(raw, source_dir: Path) -> dict:
    from ..scenario import load_scenario, scenario_from_dict

    if not isinstance(raw, dict):
        raise InputError("base", raw, "a mapping: a Table 3 point (planet, theta0_deg, ...) or scenario: FILE")
    ps = data.paper_system()
    mat = ps.material
    if "scenario" in raw:
        for k in raw:
            if k not in BASE_SCENARIO_KEYS:
                raise InputError(f"base.{k}", raw[k], "one of " + ", ".join(sorted(BASE_SCENARIO_KEYS)))
        path = Path(str(raw["scenario"]))
        if not path.is_absolute():
            cands = [source_dir / path, Path.cwd() / path, data.config_dir() / path,
                     data.config_dir() / "scenarios" / path]
            path = next((c for c in cands if c.is_file()), source_dir / path)
        scen = load_scenario(path)
        changes = {k: raw[k] for k in ("length_profile", "tether_mass_kg", "step_s") if k in raw}
        if changes:
            scen = scenario_from_dict(dict(scen.values, **changes), str(path))
        v = scen.values
        if v["release_policy"] != "minimum_eccentricity" and not v["controller"]:
            raise InputError("base.scenario.release_policy", v["release_policy"],
                             "minimum_eccentricity for a rigid-length scenario (released at the minimum of e2)")
        arr = data.arrival(v["planet"])
        base = {"kind": "controlled" if v["controller"] else "rigid", "planet": v["planet"],
                "scenario": dict(v), "scenario_file": str(path),
                "mu": arr.mu, "v_inf_m_s": arr.v_infinity, "periapsis_m": arr.periapsis_radius,
                "m1": v["main_spacecraft_mass_kg"], "m2": v["payload_mass_kg"], "length_m": v["tether_length_m"],
                "theta0": math.radians(v["theta0_deg"]), "theta_rate0": math.radians(v["theta_rate0_deg_s"]),
                "phi0": math.radians(v["phi0_deg"]), "phi_rate0": math.radians(v["phi_rate0_deg_s"]),
                "margin_rad": math.radians(v["asymptote_margin_deg"]), "rtol": v["rtol"], "atol": v["atol"],
                "design_mass_kg": v["tether_mass_kg"] if v["tether_mass_kg"] > 0 else None}
    else:
        for k in raw:
            if k not in BASE_POINT_KEYS:
                raise InputError(f"base.{k}", raw[k], "one of " + ", ".join(sorted(BASE_POINT_KEYS))
                                 + " (or scenario: FILE)")
        if "planet" not in raw or "theta0_deg" not in raw:
            raise InputError("base", raw, "planet and theta0_deg (a Table 3 point) or scenario: FILE")
        arr = data.arrival(raw["planet"])
        length = _base_value("length_km", raw.get("length_km", ps.length / 1e3), "tether_length_m", 1e3)
        base = {"kind": "rigid", "planet": str(raw["planet"]).strip().lower(),
                "mu": arr.mu, "v_inf_m_s": arr.v_infinity, "periapsis_m": arr.periapsis_radius,
                "m1": ps.main_mass, "m2": ps.payload_mass, "length_m": length,
                "theta0": math.radians(_base_value("theta0_deg", raw["theta0_deg"])),
                "theta_rate0": math.radians(_base_value("theta_rate0_deg_s", raw.get("theta_rate0_deg_s", 0.0))),
                "phi0": math.radians(_base_value("phi0_deg", raw.get("phi0_deg", 0.0))),
                "phi_rate0": math.radians(_base_value("phi_rate0_deg_s", raw.get("phi_rate0_deg_s", 0.0))),
                "margin_rad": ps.asymptote_margin_rad, "rtol": 1e-9, "atol": 1e-9,
                "design_mass_kg": _base_value("tether_mass_kg", errors.positive("base.tether_mass_kg", raw["tether_mass_kg"]))
                if "tether_mass_kg" in raw else None}
    base.update(strength_pa=mat.strength, density_kg_m3=mat.density, safety_factor=mat.safety_factor)
    # the base must be a flyby (a dispersed sample that is not one is judged, not refused: _outcome)
    check_flyby(data.heliocentric(base["planet"]), base["mu"], base["v_inf_m_s"], base["periapsis_m"],
                base["length_m"], ("base.periapsis_radius_m", "base.v_inf_m_s", "base.tether_length_m"))
    # the nominal eq-30 mass: the base case sized (rigid length: the whole flyby)
    nominal = size_tether(base_flyby(base), _material(base, mat.strength),
                          rtol=base["rtol"], atol=base["atol"]) if base["kind"] == "rigid" else None
    base["nominal_mass_kg"] = nominal.tether_mass if nominal is not None else None
    if base["design_mass_kg"] is None:
        if nominal is None:
            raise InputError("base.tether_mass_kg", 0.0, "> 0 for a controlled scenario (the flown tether)")
        base["design_mass_kg"] = nominal.tether_mass
    return base


def _base_value(name, value, schema_name=None, scale=1.0):
    """A Table 3 point's ``base.<name>`` in the range the scenario file gives that parameter
    (scenario.SCHEMA, ``schema_name``; ``scale`` from the point's unit to the parameter's), in the
    parameter's unit."""
    from ..scenario import check_value
    try:
        return check_value(schema_name or name, value * scale if isinstance(value, float) or (
            isinstance(value, int) and not isinstance(value, bool)) else value)
    except InputError as exc:
        raise InputError(f"base.{name}", value, exc.allowed) from None


def study_from_dict(raw, source: str = "<dict>", source_dir: Path | None = None) -> Study:
    if not isinstance(raw, dict):
        raise InputError("dispersion_file", source, "a mapping with base: and dispersions:")
    for k in raw:
        if k not in TOP_KEYS:
            raise InputError(str(k), raw[k], "one of " + ", ".join(sorted(TOP_KEYS)))
    if "base" not in raw:
        raise InputError("base", None, "present (a Table 3 point or scenario: FILE)")
    base = _resolve_base(raw["base"], source_dir or Path.cwd())
    disp_raw = raw.get("dispersions") or {}
    if not isinstance(disp_raw, dict):
        raise InputError("dispersions", disp_raw, "a mapping of parameter: distribution")
    dispersions = {}
    for name, spec in disp_raw.items():
        if name not in PARAMETERS:
            raise InputError(f"dispersions.{name}", spec, "one of " + ", ".join(PARAMETERS))
        conv, key, applies, _ = PARAMETERS[name]
        if applies == "controlled" and base["kind"] != "controlled":
            raise InputError(f"dispersions.{name}", spec, "only with a controlled scenario (controller: true)")
        d = _dist(name, spec)
        if math.isnan(d.center):
            d = Distribution(d.kind, base[key] / conv if key else 0.0, d.sigma, d.low, d.high)
        if name == "tension_lag_s" and (d.low < 0.0 if d.kind == "uniform" else (d.sigma > 0 and d.low < 0.0)):
            raise InputError("dispersions.tension_lag_s", spec, "a lag >= 0 s (limits: [0, null] for a normal)")
        dispersions[name] = d
    samples = errors.integer_at_least("samples", raw.get("samples", 1000), 1)
    errors.cost("samples", samples, samples, MAX_SAMPLES, "samples")
    seed = errors.integer_at_least("seed", raw.get("seed", 1), 0)
    rel = schema.DISPERSION["reliability"].within(raw.get("reliability", DEFAULT_RELIABILITY))
    chunk = errors.integer_at_least("chunk", raw.get("chunk", 25 if base["kind"] == "controlled" else 250), 1)
    ss = raw.get("scale_study") or {}
    if not isinstance(ss, dict) or any(k not in ("factors", "samples") for k in ss):
        raise InputError("scale_study", ss, "a mapping with factors: [..] and samples: N")
    factors = ss.get("factors", [0.0, 0.5, 1.0, 2.0])
    if not isinstance(factors, list):
        raise InputError("scale_study.factors", factors, "a list of factors >= 0")
    factors = tuple(sorted({errors.non_negative("scale_study.factors", f) for f in factors} | {1.0}))
    scale_samples = errors.integer_at_least(
        "scale_study.samples", ss.get("samples", 100 if base["kind"] == "controlled" else 500), 0)
    # not "survives": a three-body propagation a sample is not worth (minutes each)
    capture = schema.DISPERSION["capture"].check(raw.get("capture", schema.DISPERSION["capture"].default))
    k = schema.DISPERSION["hill_fraction"].within(raw.get("hill_fraction", STABLE_HILL_FRACTION))
    study = Study(base, dispersions, samples, seed, rel, chunk, factors, scale_samples, source, capture, k)
    check_cost(study)
    if study.controlled:
        # the nominal eq-30 mass of a controlled case: the undispersed closed loop's
        nominal = evaluate_sample(replace(study, dispersions={}), 0)
        base["nominal_mass_kg"] = nominal["required_mass_kg"]
    return study


def load_study(path) -> Study:
    path = Path(path)
    raw = data.load_yaml(path, "dispersion_file")
    return study_from_dict(raw, str(path), path.resolve().parent)


# --- one sample ---------------------------------------------------------------------------------
def _material(base: dict, strength: float) -> Material:
    return Material(strength, base["density_kg_m3"], base["safety_factor"])


def base_flyby(base: dict, values: dict | None = None, tether_mass: float = 0.0) -> Flyby:
    """The base case's flyby, with ``values`` (SI, PARAMETERS' base keys) replacing the base's."""
    v = dict(base)
    if values:
        v.update(values)
    arrival = Arrival(v["mu"], errors.positive("v_inf_km_s", v["v_inf_m_s"]),
                      errors.positive("periapsis_km", v["periapsis_m"]))
    system = TetherSystem(v["m1"], v["m2"], v["length_m"], tether_mass)
    ic = InitialConditions(v["theta0"], v["theta_rate0"], v["phi0"], v["phi_rate0"])
    return Flyby.hyperbolic(arrival, system, ic, v["margin_rad"])


def sample_stream(seed: int, index: int, stream: int) -> np.random.Generator:
    """Sample ``index``'s own generator: SeedSequence(seed).spawn(...)[index], child ``stream``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, stream)))


def draw(study: Study, index: int, scales: dict | None = None) -> dict:
    """The dispersed values of sample ``index`` in the file's units (deg, km, ...), scalars only."""
    u = sample_stream(study.seed, index, STREAM_SCALARS).random(len(SCALARS))
    out = {}
    for j, name in enumerate(SCALARS):
        d = study.dispersions.get(name)
        if d is not None:
            out[name] = d.draw(float(u[j]), 1.0 if scales is None else scales.get(name, 1.0))
    return out


def _si_values(study: Study, drawn: dict) -> dict:
    vals = {}
    for name, x in drawn.items():
        conv, key, _, _ = PARAMETERS[name]
        if key is not None:
            vals[key] = x * conv
    return vals


def evaluate_sample(study: Study, index: int, scales: dict | None = None, profile=None) -> dict:
    """One sample: its drawn values and outcome (a row of FIELDS)."""
    drawn = draw(study, index, scales)
    row = {k: math.nan for k in FIELDS}
    row["sample"] = index
    for name in PARAMETERS:
        if name in drawn:
            row[f"x_{name}"] = drawn[name]
    vals = _si_values(study, drawn)
    base = study.base
    strength = vals.pop("strength_pa", base["strength_pa"])
    try:
        material = _material(base, strength)
        fb = base_flyby(base, vals, tether_mass=0.0)
        if study.controlled:
            _controlled_sample(study, index, fb, material, drawn, scales or {}, row, profile)
        else:
            _rigid_sample(study, fb, material, drawn.get("release_time_s", 0.0), row)
    except InputError:       # the core refused a dispersed value (its range checks)
        row["outcome"] = FAIL_INVALID
    except IntegrationError:
        row["outcome"] = FAIL_INTEGRATION
    return row


def _rigid_sample(study: Study, fb: Flyby, material: Material, release_dt: float, row: dict):
    base = study.base
    r = size_tether(fb, material, rtol=base["rtol"], atol=base["atol"])
    sol = r.solution
    design = base["design_mass_kg"]
    if r.tether_mass == design:
        e2, f_min, tmax, tmin = r.e2_min, r.f_at_e2_min, r.tension_max, r.tension_min
    else:
        # the flown tether is the design one: with a fixed length the libration is the same,
        # only the masses' positions (r1, r2) and the tension scale change
        K.set_tether_mass(sol.p, design)
        s = summarize(sol)
        e2, f_min, tmax, tmin = s.e2_min, s.f_at_e2_min, s.tension_max, s.tension_min
    f_rel = f_min
    e2_rel = e2
    if release_dt != 0.0:
        c = fb.conic
        f_rel = min(max(c.true_anomaly_at(c.time_from_periapsis(f_min) + release_dt), sol.f_start), sol.f_end)
        e2_rel = sol.quantity(K.Q_PAYLOAD_ECC, f_rel)
    apo = body_elements(sol, f_rel, K.BODY_PAYLOAD)["apoapsis_m"]
    row.update(outcome=_outcome(validity(sol, f_rel, data.heliocentric(base["planet"]), tmin)), e2_release=e2_rel,
               e2_min=e2, f_release_deg=math.degrees(f_rel), tension_max_n=tmax, tension_min_n=tmin,
               required_mass_kg=r.tether_mass, length_max_m=fb.system.length, apoapsis_m=apo)


def _outcome(v) -> int:
    """OK, or the outcome of the first condition core.capture.violation finds ``v`` violates."""
    bad = violation(v)
    return OK if bad is None else INVALID_OUTCOMES[bad[0]]


# --- the sampled closed loop (controlled cases) ----------------------------------------------------
@njit(cache=True)
def _step_anomaly(k, f_start, timing):
    """The true anomaly of step k, as FlybyStepper.true_anomaly_of_step computes it;
    timing = [t_start, duration, step_s, ecc, mu, slr]."""
    if k == 0:
        return f_start
    return true_anomaly_at(timing[0] + min(k * timing[2], timing[1]), timing[3], timing[4], timing[5])


@njit(cache=True)
def _record(k, f, y, p, e2_out, tcm_out, length_out, ys_out):
    """What the release monitor and the sizing read at step k, as core.kernels.snapshot computes it
    (e2 by the same operations as kernels.orbital_elements); the state is kept for the payload's
    orbit at the step of the cut (``_apoapsis_at``)."""
    e2_out[k] = K.body_eccentricity(f, y, p, K.BODY_PAYLOAD)
    tcm_out[k] = K.tension_cm(f, y, p)
    length_out[k] = y[4] * K.nominal_length(p)
    for j in range(y.shape[0]):
        ys_out[k, j] = y[j]


@njit(cache=True)
def _apoapsis_at(f, y, p):
    """The payload's osculating apoapsis radius (m; inf when unbound) at (f, y), as kernels.snapshot."""
    pos = np.empty(3)
    vel = np.empty(3)
    el = np.empty(7)
    K.body_state(f, y, p, K.BODY_PAYLOAD, pos, vel)
    K.orbital_elements(pos, vel, K.gravitational_parameter(p), el)
    return el[4]


@njit(cache=True)
def closed_loop(k0, k_stop, stop_below, threshold, seen_noise, fs, timing, y, state, p_hold, p_law, prof_f, prof_l,
                rtol, atol, tension_min, tension_max, bias, lag_alpha, noise, e2_out, tcm_out, length_out, ys_out):
    """Steps k0 .. k_stop of the sampled closed loop (core.stepper's zero-order hold): eq (43)
    evaluated on the state of every step, its clamped command through the actuator (bias,
    first-order lag with lag_alpha = 1 - exp(-step/tau), additive noise) and held over the
    step. ``y`` and ``state`` = [h, actuator output] carry the loop from one call to the next.
    Records e2, the tension at the centre of mass (eq 29) and the length at every step; with
    ``stop_below`` it stops at the first step whose e2 + seen_noise is below ``threshold``.
    The step anomalies ``fs`` are filled as the loop reaches them (``_step_anomaly``, where fs is still
    NaN; fs[k0] is known): a sample that is cut at periapsis does not solve Kepler's equation for the
    rest of the flyby, and the samples of one conic share the array (``_step_anomalies``).
    Returns (last step reached, fault: 0 none, 1 slack tether, 2 integration failed)."""
    no_nodes = np.zeros(0)
    one_f = np.zeros(1)
    one_l = np.ones(1)
    if k0 == 0:
        _record(0, fs[0], y, p_hold, e2_out, tcm_out, length_out, ys_out)
        if stop_below and e2_out[0] + seen_noise[0] < threshold:
            return 0, 0
    for k in range(k0, k_stop):
        f = fs[k]
        one_l[0] = K.commanded_length(f, prof_f, prof_l)
        t = K.control_tension(f, y, p_law, one_f, one_l)
        if not math.isfinite(t):
            t = tension_min
        t = min(max(t, tension_min), tension_max)
        if k == 0:
            state[1] = t + bias
        else:
            state[1] += lag_alpha * (t + bias - state[1])
        applied = state[1] + noise[k]
        if not applied > 0.0:
            return k, 1
        K.set_held_tension(p_hold, applied)
        if math.isnan(fs[k + 1]):
            fs[k + 1] = _step_anomaly(k + 1, fs[0], timing)
        ts, ys, nfev, status, h_next = dop853.integrate(K.RHS_HELD_TENSION, f, fs[k + 1], y, p_hold, no_nodes, no_nodes, rtol,
                                                        atol, state[0], 100_000)
        last = ys.shape[0] - 1
        ok = status == dop853.STATUS_OK and ys[last, 4] > 0.0
        for j in range(y.shape[0]):
            if not math.isfinite(ys[last, j]):
                ok = False
        if not ok:
            return k, 2
        state[0] = h_next
        for j in range(y.shape[0]):
            y[j] = ys[last, j]
        _record(k + 1, fs[k + 1], y, p_hold, e2_out, tcm_out, length_out, ys_out)
        if tcm_out[k + 1] <= 0.0:
            return k + 1, 1
        if stop_below and e2_out[k + 1] + seen_noise[k + 1] < threshold:
            return k + 1, 0
    return k_stop, 0


RELEASE_LOOKAHEAD_STEPS = 32
_ANOMALIES = {}      # the step anomalies of the last conic flown in this process (see _step_anomalies)


def _step_anomalies(f_start: float, timing: np.ndarray, n: int) -> np.ndarray:
    """The array of step anomalies closed_loop fills, shared by the samples of one conic: they are a
    function of (f_start, timing) alone, so a sample reads what an earlier one solved. One conic is
    kept (a dispersed arrival makes every sample's conic its own)."""
    key = (f_start, n) + tuple(timing)
    fs = _ANOMALIES.get(key)
    if fs is None:
        _ANOMALIES.clear()
        fs = np.full(n + 1, np.nan)
        fs[0] = f_start
        _ANOMALIES[key] = fs
    return fs


def _controlled_sample(study: Study, index: int, fb0: Flyby, material: Material, drawn: dict, scales: dict,
                       row: dict, profile=None):
    from ..core.release import ReleaseMonitor

    base = study.base
    sc = base["scenario"]
    fb = fb0.with_system(fb0.system.with_tether_mass(base["design_mass_kg"]))
    c = fb.conic
    step = sc["step_s"]
    t_start = c.time_from_periapsis(fb.f_start)
    duration = c.time_from_periapsis(fb.f_end) - t_start
    n = max(1, int(math.ceil(duration / step - 1e-9)))
    timing = np.array([t_start, duration, step, c.eccentricity, c.mu, c.semi_latus_rectum])
    fs = _step_anomalies(fb.f_start, timing, n)
    p_hold = fb.params()
    K.set_mode(p_hold, K.MODE_HELD_TENSION)
    p_law = p_hold.copy()
    K.set_length_law(p_law, sc["k1"], sc["k2"])
    vals = np.asarray(sc["length_profile"] if profile is None else profile, float)
    if len(vals) == 1:
        prof_f, prof_l = np.array([fb.f_start, fb.f_end]), np.array([vals[0], vals[0]])
    else:
        prof_f, prof_l = np.linspace(fb.f_start, fb.f_end, len(vals)), vals
    noise = np.zeros(n)
    d = study.dispersions.get("tension_noise_n")
    if d is not None and d.sigma > 0.0:
        noise = d.sigma * scales.get("tension_noise_n", 1.0) * sample_stream(
            study.seed, index, STREAM_TENSION_NOISE).standard_normal(n)
    seen_noise = np.zeros(n + 1)
    d = study.dispersions.get("release_e2_noise")
    if d is not None and d.sigma > 0.0:
        seen_noise = d.sigma * scales.get("release_e2_noise", 1.0) * sample_stream(
            study.seed, index, STREAM_E2_NOISE).standard_normal(n + 1)
    tau = drawn.get("tension_lag_s", 0.0)
    alpha = 1.0 if tau <= 0.0 else -math.expm1(-step / tau)
    bias = drawn.get("tension_bias_n", 0.0)
    delay = int(round(drawn.get("release_time_s", 0.0) / step))
    e2 = np.full(n + 1, np.nan)
    tcm = np.full(n + 1, np.nan)
    length = np.full(n + 1, np.nan)
    ys = np.empty((n + 1, 6))
    y = fb.initial_state()
    state = np.zeros(2)
    threshold = sc["capture_eccentricity"]
    by_threshold = sc["release_policy"] != "true_anomaly"

    def advance(k0, k_stop, stop_below):
        return closed_loop(k0, k_stop, stop_below, threshold, seen_noise, fs, timing, y, state, p_hold, p_law, prof_f,
                           prof_l, sc["rtol"], sc["atol"], sc["tension_min_n"], sc["tension_max_n"], bias, alpha,
                           noise, e2, tcm, length, ys)

    # up to the first sample the monitor could act on (the whole flyby for a release by true anomaly);
    # the monitor (core.release) remembers three samples: it is fed from two samples before that
    done, fault = advance(0, n, by_threshold)
    monitor = ReleaseMonitor(sc["release_policy"], threshold, math.radians(sc["release_true_anomaly_deg"]))
    fired = None
    fed = max(0, done - 2) if by_threshold else 0
    while fired is None:
        for k in range(fed, done + 1):
            if monitor.update(float(fs[k]), float(e2[k] + seen_noise[k])):
                fired = k
                break
        fed = done + 1
        if fired is not None or fault or done >= n:
            break
        done, fault = advance(done, min(n, done + RELEASE_LOOKAHEAD_STEPS), False)
    k_rel = None if fired is None else min(max(fired + delay, 0), n)
    if k_rel is not None and k_rel > done and not fault:
        done, fault = advance(done, k_rel, False)
    upto = done if k_rel is None or k_rel > done else k_rel
    row.update(e2_min=float(np.min(e2[:upto + 1])), length_max_m=float(np.max(length[:upto + 1])),
               tension_max_n=float(np.max(tcm[:upto + 1])), tension_min_n=float(np.min(tcm[:upto + 1])))
    # eq (30) from the peak tension up to the cut (or over what was flown, when there is none: the tether
    # must hold that too), eq (31) at the longest length reached
    row["required_mass_kg"] = material.density * material.area_for(row["tension_max_n"]) * row["length_max_m"]
    if k_rel is None or k_rel > done:
        row["outcome"] = FAIL_SLACK if fault == 1 else FAIL_INTEGRATION if fault == 2 else FAIL_NO_RELEASE
        if fault == 2:
            row["required_mass_kg"] = math.nan
        return
    # the closed loop faults (FAIL_SLACK) where the delivered tension reaches <= 0: a released sample had none
    per = elements_of(fs[k_rel], ys[k_rel], p_hold, K.BODY_PAYLOAD)["periapsis_m"]
    v = run_validity(fb, float(fs[k_rel]), data.heliocentric(base["planet"]), 0.0, per, row["length_max_m"])
    row.update(outcome=_outcome(v), e2_release=float(e2[k_rel]), f_release_deg=math.degrees(fs[k_rel]),
               apoapsis_m=float(_apoapsis_at(fs[k_rel], ys[k_rel], p_hold)))


# --- chunks -------------------------------------------------------------------------------------
def evaluate_chunk(spec: dict) -> dict:
    """Samples [start, stop) of one variant (scale vector). Runs in a worker process."""
    study = spec["study"]
    indices = range(spec["start"], spec["stop"])
    rows = [evaluate_sample(study, i, spec["scales"]) for i in indices]
    return {"key": spec["key"], "arrays": {k: np.array([r[k] for r in rows], float) for k in FIELDS}}


def variants(study: Study) -> list:
    """("main", {}) and, for the scale study, one variant per (dispersion, factor != 1)."""
    out = [("main", {}, study.samples)]
    n = min(study.samples, study.scale_samples)
    if n > 0:
        for name, d in study.dispersions.items():
            if d.kind == "normal" and d.sigma == 0.0:
                continue
            for fct in study.scale_factors:
                if fct != 1.0:
                    out.append((f"{name}@{fct:g}", {name: fct}, n))
    return out


def check_cost(study: Study) -> None:
    """Every flyby the study draws, the main study's and each scale-study variant's (dispersions x
    factors x samples), at most MAX_SAMPLES in all: refused before any is drawn, naming the count
    that makes it."""
    main = study.samples
    total = sum(n for _, _, n in variants(study))
    if total > main:
        errors.cost("scale_study", f"{len(study.scale_factors)} factors x {study.scale_samples} samples",
                    total, MAX_SAMPLES, "samples in all")
    errors.cost("samples", main, main, MAX_SAMPLES, "samples")


def chunk_specs(study: Study) -> list:
    from .search import _manifest_hash

    specs = []
    what = _manifest_hash(study.manifest())
    for label, scales, n in variants(study):
        for start in range(0, n, study.chunk):
            stop = min(n, start + study.chunk)
            specs.append({"key": f"{label}_{start:08d}_{stop:08d}", "variant": label, "scales": scales,
                          "start": start, "stop": stop, "study": study, "size": stop - start,
                          # what the chunk's stored hash is of (search.spec_hash): never reused for another study
                          "ident": {"study": what, "variant": label, "scales": scales, "start": start,
                                    "stop": stop}})
    return specs


class Progress:
    """tqdm over samples (stderr), with ETA."""

    def __init__(self, specs: list, label: str = "montecarlo"):
        self.total = sum(s["stop"] - s["start"] for s in specs)
        self.per_chunk = self.total / max(1, len(specs))
        self.label = label
        self.bar = None

    def __call__(self, done, total, resumed=False):
        import sys

        from tqdm import tqdm
        n = min(self.total, int(round(done * self.per_chunk)))
        if self.bar is None:
            self.bar = tqdm(total=self.total, unit="sample", file=sys.stderr, desc=self.label, mininterval=0.5,
                            dynamic_ncols=True, initial=n)
            return
        self.bar.update(n - self.bar.n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


@dataclass
class Result:
    study: Study
    table: dict                       # FIELDS -> array over the main run's samples
    scale_tables: dict = field(default_factory=dict)   # variant -> table
    wall_s: float = 0.0


def run(study: Study, out_dir, *, scheduler=None, workers=None, progress=None, interrupt=None,
        fresh: bool = False) -> Result:
    """Every chunk not yet on disk, locally (processes) or on Dask; then the assembled tables."""
    from . import search as S

    t0 = time.perf_counter()
    if workers is not None:
        errors.integer_at_least("workers", workers, 1)
        errors.cost("workers", workers, workers, S.MAX_WORKERS, "processes")
    out_dir = Path(out_dir)
    chunk_dir = S._prepare_out(out_dir, study, fresh)
    specs = chunk_specs(study)
    res = S.run_chunks(specs, chunk_dir, evaluate_chunk, FIELDS, nan_ok=True, scheduler=scheduler,
                       workers=workers, progress=progress, interrupt=interrupt)
    tables = {}
    for label, _, n in variants(study):
        parts = [res[s["key"]] for s in specs if s["variant"] == label]
        tables[label] = {k: np.concatenate([p[k] for p in parts]) for k in FIELDS}
    main = tables.pop("main")
    return Result(study, main, tables, time.perf_counter() - t0)


# --- statistics ---------------------------------------------------------------------------------
def wilson_interval(successes: int, n: int, z: float = Z95):
    """The Wilson score interval for a binomial proportion."""
    if n <= 0:
        return [0.0, 1.0]
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return [max(0.0, centre - half), min(1.0, centre + half)]


def captured_mask(table: dict, criterion: str = "bound", k: float = STABLE_HILL_FRACTION,
                  hill_radius: float = math.inf) -> np.ndarray:
    """Released samples captured by ``criterion`` (core.capture.is_captured; stable: the apoapsis
    at release at most k Hill radii)."""
    ok = table["outcome"] == OK
    q = [apoapsis_over_hill(float(a), hill_radius) if math.isfinite(hill_radius) else math.inf
         for a in table["apoapsis_m"]]
    return ok & np.array([is_captured(criterion, float(e), h, k) for e, h in zip(table["e2_release"], q)], bool)


def margin_mask(table: dict) -> np.ndarray:
    ok = table["outcome"] == OK
    return ok & np.array([meets_design_margin(float(e)) for e in table["e2_release"]])


def _quantiles(x: np.ndarray) -> dict:
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return {"p01": None, "p50": None, "p99": None}
    q = np.quantile(x, [0.01, 0.5, 0.99])
    return {"p01": float(q[0]), "p50": float(q[1]), "p99": float(q[2])}


def _hill_quantiles(table: dict, hill: float) -> dict:
    """Quantiles of the released payloads' apoapsis in Hill radii (an unbound orbit counts as infinite)."""
    q = np.array([apoapsis_over_hill(float(a), hill) for a, o in zip(table["apoapsis_m"], table["outcome"])
                  if o == OK])
    if len(q) == 0:
        return {"p01": None, "p50": None, "p99": None}
    v = np.quantile(q, [0.01, 0.5, 0.99], method="inverted_cdf")
    return {k: float(x) if math.isfinite(x) else None for k, x in zip(("p01", "p50", "p99"), v)}


def mass_for_reliability(required: np.ndarray, reliability: float):
    """The least mass m with at least ``reliability`` of all samples needing <= m (an order
    statistic, rank ceil(q N)); None if the invalid samples alone exceed 1 - q."""
    n = len(required)
    req = np.sort(required[np.isfinite(required)])
    rank = int(math.ceil(reliability * n - 1e-9))
    if rank < 1:
        rank = 1
    if rank > len(req):
        return None, rank
    return float(req[rank - 1]), rank


def influence(table: dict, study: Study, bins: int = 20) -> dict:
    """How much of e2's variance each dispersed scalar explains alone: the correlation ratio
    eta^2 = Var(E[e2 | x]) / Var(e2), E[e2 | x] by quantile bins of x (it sees non-monotone
    effects, such as e2's minimum in the initial rate). Largest first. With independent x the
    estimate is biased up by about (bins - 1) / N: smaller values are noise."""
    ok = (table["outcome"] == OK) & np.isfinite(table["e2_release"])
    e2 = table["e2_release"][ok]
    out = {}
    total = float(np.var(e2)) if len(e2) > 1 else 0.0
    for name in study.dispersions:
        x = table[f"x_{name}"][ok]
        if PARAMETERS[name][3] != "scalar" or len(x) < 2 * bins or np.ptp(x) == 0.0 or total == 0.0:
            continue
        edges = np.quantile(x, np.linspace(0.0, 1.0, bins + 1))
        which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
        means = np.array([e2[which == b].mean() if np.any(which == b) else e2.mean() for b in range(bins)])
        counts = np.bincount(which, minlength=bins)
        out[name] = float(np.sum(counts * (means - e2.mean()) ** 2) / len(e2) / total)
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


RULE_TEXT = {"bound": "e2 < 1", "margin": "e2 < 0.995", "stable": "bound, apoapsis <= k r_H"}


def rule_mask(study: Study, table: dict, criterion: str | None = None) -> np.ndarray:
    """The samples captured by the study's rule (``--capture``), or by ``criterion``."""
    return captured_mask(table, criterion or study.capture, study.hill_fraction, data.hill_radius(study.base["planet"]))


def statistics(result: Result) -> dict:
    study = result.study
    t = result.table
    n = len(t["sample"])
    cap = rule_mask(study, t)
    bound = rule_mask(study, t, "bound")
    stable = rule_mask(study, t, "stable")
    hill = data.hill_radius(study.base["planet"])
    mar = margin_mask(t)
    outcome = t["outcome"].astype(int)
    failures = {}
    for code, reason in REASONS.items():
        idx = np.flatnonzero(outcome == code)
        if len(idx):
            failures[reason] = {"count": int(len(idx)), "samples": [int(t["sample"][i]) for i in idx[:10]]}
    m_rel, rank = mass_for_reliability(t["required_mass_kg"], study.reliability)
    design = study.base["design_mass_kg"]
    holds = int(np.sum(t["required_mass_kg"] <= design))
    scale = {}
    for label, tab in result.scale_tables.items():
        name, fct = label.rsplit("@", 1)
        c = int(rule_mask(study, tab).sum())
        scale.setdefault(name, []).append({"factor": float(fct), "captured_fraction": c / len(tab["sample"]),
                                           "captured_ci95": wilson_interval(c, len(tab["sample"]))})
    n_scale = min(study.samples, study.scale_samples)
    for name in scale:
        c = int(cap[:n_scale].sum())
        scale[name].append({"factor": 1.0, "captured_fraction": c / n_scale,
                            "captured_ci95": wilson_interval(c, n_scale)})
        scale[name].sort(key=lambda r: r["factor"])
    tmax = t["tension_max_n"]
    return {
        "samples": n, "wall_s": result.wall_s, "seed": study.seed, "base_kind": study.base["kind"], "planet": study.base["planet"],
        "captured": int(cap.sum()), "captured_fraction": float(cap.sum()) / n,
        "captured_ci95": wilson_interval(int(cap.sum()), n), "interval_method": INTERVAL_METHOD,
        "capture": study.capture, "capture_rule": RULE_TEXT[study.capture], "hill_fraction": study.hill_fraction,
        "hill_radius_m": hill,
        "bound_fraction": float(bound.sum()) / n, "bound_ci95": wilson_interval(int(bound.sum()), n),
        "stable_fraction": float(stable.sum()) / n, "stable_ci95": wilson_interval(int(stable.sum()), n),
        "apoapsis_hill_quantiles": _hill_quantiles(t, hill),
        "bound_eccentricity": BOUND_ECCENTRICITY,
        "design_margin_eccentricity": DESIGN_MARGIN_ECCENTRICITY,
        "design_margin_fraction": float(mar.sum()) / n, "design_margin_ci95": wilson_interval(int(mar.sum()), n),
        "e2_quantiles": _quantiles(t["e2_release"]), "e2_min_quantiles": _quantiles(t["e2_min"]),
        "tension_max_quantiles": dict(_quantiles(tmax), max=float(np.nanmax(tmax)) if np.isfinite(tmax).any()
                                      else None),
        "reliability": study.reliability, "tether_mass_for_reliability_kg": m_rel, "reliability_rank": rank,
        "nominal_tether_mass_kg": study.base["nominal_mass_kg"], "design_tether_mass_kg": design,
        "design_mass_holds_fraction": holds / n,
        "required_mass_quantiles": _quantiles(t["required_mass_kg"]),
        "failures": failures, "influence_eta2_e2": influence(t, study), "capture_vs_scale": scale,
        "dispersions": {k: d.as_dict() for k, d in study.dispersions.items()},
    }


# --- files --------------------------------------------------------------------------------------
def write_outputs(result: Result, stats: dict, out_dir) -> dict:
    from ..outputs import write_json, write_table

    out_dir = Path(out_dir)
    files = {"table": str(write_table(out_dir / "samples.csv", result.table))}
    files["figures"] = figures(result, stats, out_dir)
    stats = dict(stats, files=files)
    files["summary"] = str(out_dir / "summary.json")
    write_json(out_dir / "summary.json", _clean(stats))
    return files


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


LABELS = {"v_inf_km_s": "v_inf [km/s]", "periapsis_km": "periapsis radius [km]", "theta0_deg": "θ0 [deg]",
          "theta_rate0_deg_s": "dθ/dt(0) [deg/s]", "phi0_deg": "φ0 [deg]", "phi_rate0_deg_s": "dφ/dt(0) [deg/s]",
          "release_time_s": "release time error [s]", "strength_pa": "strength [Pa]",
          "tension_bias_n": "tension bias [N]", "tension_lag_s": "actuator lag [s]",
          "tension_noise_n": "tension noise σ [N]", "release_e2_noise": "e2 estimate noise σ"}


def figures(result: Result, stats: dict, out_dir: Path) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..outputs import save_figure

    t = result.table
    files = []
    ok = (t["outcome"] == OK) & np.isfinite(t["e2_release"])
    name = f"{result.study.base['planet']}, {stats['samples']} samples"
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    e2 = t["e2_release"][ok]
    if len(e2):
        ax.hist(e2, bins=min(80, max(10, int(math.sqrt(len(e2))))), color="C0", alpha=0.8)
    ax.axvline(BOUND_ECCENTRICITY, color="r", lw=1.0, label="bound orbit e2 < 1")
    ax.axvline(DESIGN_MARGIN_ECCENTRICITY, color="k", lw=1.0, ls="--", label="design margin 0.995")
    lo, hi = stats["captured_ci95"]
    ax.set_title(f"{name}: captured {100 * stats['captured_fraction']:.1f} % "
                 f"(95 % {100 * lo:.1f}-{100 * hi:.1f} %)", fontsize=10)
    ax.set_xlabel("payload eccentricity e2 at release")
    ax.set_ylabel("samples")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    files.append(str(save_figure(fig, out_dir / "e2_histogram.png")))
    plt.close(fig)

    scale = stats["capture_vs_scale"]
    if scale:
        fig, ax = plt.subplots(figsize=(7.5, 4.2))
        for i, (pname, rows) in enumerate(scale.items()):
            x = np.array([r["factor"] for r in rows])
            y = np.array([r["captured_fraction"] for r in rows])
            err = np.clip(np.array([[r["captured_fraction"] - r["captured_ci95"][0] for r in rows],
                                    [r["captured_ci95"][1] - r["captured_fraction"] for r in rows]]), 0.0, None)
            ax.errorbar(x + 0.01 * (i - len(scale) / 2), y, yerr=err, marker="o", capsize=3,
                        label=LABELS.get(pname, pname))
        ax.set_xlabel("scale of one dispersion (the others at their nominal scale)")
        ax.set_ylabel(f"captured fraction ({RULE_TEXT[result.study.capture]})")
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(f"{result.study.base['planet']}: capture against each dispersion's scale "
                     f"({min(result.study.samples, result.study.scale_samples)} samples per point, 95 % Wilson)",
                     fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        files.append(str(save_figure(fig, out_dir / "capture_vs_scale.png")))
        plt.close(fig)

    infl = [k for k in stats["influence_eta2_e2"]]
    if infl:
        fig, axes = plt.subplots(1, 2 if len(infl) > 1 else 1, figsize=(11 if len(infl) > 1 else 6, 4.2))
        axes = np.atleast_1d(axes)
        cap = rule_mask(result.study, t)[ok]
        x1 = t[f"x_{infl[0]}"][ok]
        axes[0].scatter(x1, e2, s=4, c=np.where(cap, "C0", "C3"), alpha=0.6)
        axes[0].axhline(BOUND_ECCENTRICITY, color="r", lw=0.8)
        axes[0].axhline(DESIGN_MARGIN_ECCENTRICITY, color="k", lw=0.8, ls="--")
        axes[0].set_xlabel(LABELS.get(infl[0], infl[0]))
        axes[0].set_ylabel("e2 at release")
        axes[0].set_title(f"most influential: {infl[0]} (alone explains "
                          f"{100 * stats['influence_eta2_e2'][infl[0]]:.0f} % of e2's variance)", fontsize=9)
        if len(infl) > 1:
            x2 = t[f"x_{infl[1]}"][ok]
            axes[1].scatter(x1[cap], x2[cap], s=4, c="C0", alpha=0.6, label="captured")
            axes[1].scatter(x1[~cap], x2[~cap], s=4, c="C3", alpha=0.6, label="not captured")
            axes[1].set_xlabel(LABELS.get(infl[0], infl[0]))
            axes[1].set_ylabel(LABELS.get(infl[1], infl[1]))
            axes[1].set_title(f"the two most influential ({infl[1]}: "
                              f"{100 * stats['influence_eta2_e2'][infl[1]]:.1f} %)", fontsize=9)
            axes[1].legend(fontsize=8, markerscale=3)
        for a in axes:
            a.grid(alpha=0.3)
        fig.tight_layout()
        files.append(str(save_figure(fig, out_dir / "influence_scatter.png")))
        plt.close(fig)
    return files


def summary_text(stats: dict, files: dict) -> str:
    lo, hi = stats["captured_ci95"]
    m = stats["tether_mass_for_reliability_kg"]
    lines = [f"{stats['planet']} ({stats['base_kind']}), {stats['samples']} samples, seed {stats['seed']}: "
             f"captured ({stats['capture_rule']}) {100 * stats['captured_fraction']:.2f} % "
             f"(95 % Wilson {100 * lo:.2f}-{100 * hi:.2f} %), "
             f"design margin (e2 < 0.995) {100 * stats['design_margin_fraction']:.2f} %, "
             f"stable (apoapsis <= {stats['hill_fraction']:g} r_H) {100 * stats['stable_fraction']:.2f} %",
             f"  e2 at release p01/p50/p99: " + ", ".join(
                 "n/a" if v is None else f"{v:.5f}" for v in stats["e2_quantiles"].values()),
             f"  tether mass holding the peak tension in {100 * stats['reliability']:.1f} % of samples: "
             + ("n/a" if m is None else f"{m:.2f} kg")
             + (f" (eq-30 nominal {stats['nominal_tether_mass_kg']:.2f} kg)" if stats["nominal_tether_mass_kg"] else "")
             + f"; the design {stats['design_tether_mass_kg']:.2f} kg holds in "
               f"{100 * stats['design_mass_holds_fraction']:.1f} %"]
    for reason, f in stats["failures"].items():
        lines.append(f"  {f['count']} samples: {reason}")
    lines.append(f"  wrote {files['table']}, {', '.join(files['figures'])}, {files['summary']}")
    return "\n".join(lines)


# --- the report's dispersion section ----------------------------------------------------------------
REPORT_STUDY = "venus_optimum_realistic.yaml"


def report_section(rep, work: Path, quick: bool = False, progress=None) -> dict:
    """The dispersion section of the report: the Venus optimum under the errors of
    config/montecarlo/venus_optimum_realistic.yaml (each documented there)."""
    if progress:
        progress("Dispersions (Monte Carlo)")
    path = data.config_dir() / "montecarlo" / REPORT_STUDY
    study = load_study(path)
    if quick:
        study = replace(study, samples=min(study.samples, 1000), scale_samples=200)
    res = run(study, Path(work), workers=None)
    stats = statistics(res)
    files = write_outputs(res, stats, Path(work))
    lo, hi = stats["captured_ci95"]
    rows = []
    for name, d in study.dispersions.items():
        spread = f"σ = {d.sigma:g}" if d.kind == "normal" else f"uniform {d.low:g} .. {d.high:g}"
        rows.append([LABELS.get(name, name), spread])
    rep.table(["dispersion (1σ)", "value"], rows)
    m = stats["tether_mass_for_reliability_kg"]
    rep.p(f"{stats['samples']} samples (seed {stats['seed']}) around the Venus optimum (θ0 = 95°, 0.16 deg/s, "
          f"100 km): the payload is captured (bound orbit, e2 < 1) in {100 * stats['captured_fraction']:.1f} % "
          f"of them (95 % Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %), with the design margin (e2 < 0.995) in "
          f"{100 * stats['design_margin_fraction']:.1f} %. e2 at release: median "
          f"{stats['e2_quantiles']['p50']:.5f}, 99th percentile {stats['e2_quantiles']['p99']:.5f}.")
    infl = stats["influence_eta2_e2"]
    if infl:
        top = next(iter(infl))
        curve = {r["factor"]: r for r in stats["capture_vs_scale"].get(top, [])}
        text = (f"The most influential error is {LABELS.get(top, top)}: alone it explains "
                f"{100 * infl[top]:.0f} % of the variance of e2 (correlation ratio; the next: "
                + ", ".join(f"{LABELS.get(k, k)} {100 * v:.1f} %" for k, v in list(infl.items())[1:3])
                + f"; with 20 bins, values below about 19/N = {100 * 19 / stats['samples']:.1f} % are sampling noise).")
        if curve:
            text += " Capture with that error scaled by " + ", ".join(
                f"{f:g}: {100 * r['captured_fraction']:.0f} %" for f, r in sorted(curve.items())) + \
                " (the other errors as stated)."
        rep.p(text)
    rep.table(["tether mass (eqs 30-31, safety factor F included)", "kg"],
              [["nominal, sized at the optimum (the paper: 37.1 kg)", f"{stats['nominal_tether_mass_kg']:.2f}"],
               [f"holds the peak tension in {100 * study.reliability:.1f} % of the samples",
                "n/a" if m is None else f"{m:.2f}"],
               ["fraction of the samples the nominal tether holds", f"{100 * stats['design_mass_holds_fraction']:.1f} %"]])
    rep.p("A sample's tether holds when its cross-section is at least eq (30)'s F·T_max/σ for that sample's "
          "peak tension and strength; the robust mass is the order statistic of the samples' eq (30)-(31) masses "
          f"at rank ⌈{study.reliability:g}·N⌉. The errors and why they were chosen: config/montecarlo/{REPORT_STUDY}.")
    for f in files["figures"]:
        rep.fig(f, {"e2_histogram.png": "Dispersions — e2 at release",
                    "capture_vs_scale.png": "Dispersions — capture against each dispersion's scale",
                    "influence_scatter.png": "Dispersions — the most influential errors"}[Path(f).name],
                f"montecarlo_{Path(f).name}")
    return stats
