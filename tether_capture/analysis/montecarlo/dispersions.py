"""The dispersion file of a Monte Carlo study: its base case, the distributions of the dispersible
parameters, the run's settings (``Study``), and the base case's flyby with dispersed values.

The dispersible parameters are in a fixed order: parameter j of sample i always takes the j-th
uniform of that sample's stream, whichever others are dispersed (common random numbers).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ... import data
from ...core import errors, schema
from ...core.errors import InputError
from ...core.capture import STABLE_HILL_FRACTION, check_flyby


DEFAULT_RELIABILITY = 0.997


MAX_SAMPLES = schema.ARGUMENTS["study_samples"].high   # core/schema.py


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


STREAM_SCALARS, STREAM_TENSION_NOISE = 0, 1


TOP_KEYS = {"base", "dispersions", "samples", "seed", "reliability", "chunk", "scale_study", "capture",
            "hill_fraction"}


BASE_POINT_KEYS = {"planet", "theta0_deg", "theta_rate0_deg_s", "phi0_deg", "phi_rate0_deg_s", "length_km",
                   "tether_mass_kg"}


BASE_SCENARIO_KEYS = {"scenario", "length_profile", "tether_mass_kg", "step_s"}


DIST_KEYS = {"dist", "sigma", "mean", "range", "limits"}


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
            from scipy.special import ndtr, ndtri      # here: a file is checked before scipy loads

            a = ndtr((self.low - self.center) / self.sigma) if math.isfinite(self.low) else 0.0
            b = ndtr((self.high - self.center) / self.sigma) if math.isfinite(self.high) else 1.0
            x = self.center + self.sigma * float(ndtri(a + u * (b - a)))
        return x if scale == 1.0 else self.center + scale * (x - self.center)

    @property
    def lowest(self) -> float:
        """The least value it draws (unscaled): the range's or the truncation's low end, the centre of
        a normal of zero sigma."""
        return self.center if self.kind == "normal" and self.sigma == 0.0 else self.low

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
    from ...scenario import load_scenario, scenario_from_dict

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
    if base["design_mass_kg"] is None and base["kind"] != "rigid":
        raise InputError("base.tether_mass_kg", 0.0, "> 0 for a controlled scenario (the flown tether)")
    return base


def _size_nominal(base: dict) -> None:
    """The nominal eq-30 mass: the base case sized (rigid length: the whole flyby); after every
    check of the file, since it integrates."""
    from ...core import size_tether

    nominal = size_tether(base_flyby(base), _material(base, base["strength_pa"]),
                          rtol=base["rtol"], atol=base["atol"]) if base["kind"] == "rigid" else None
    base["nominal_mass_kg"] = nominal.tether_mass if nominal is not None else None
    if base["design_mass_kg"] is None:
        base["design_mass_kg"] = nominal.tether_mass


def _base_value(name, value, schema_name=None, scale=1.0):
    """A Table 3 point's ``base.<name>`` in the range the scenario file gives that parameter
    (scenario.SCHEMA, ``schema_name``; ``scale`` from the point's unit to the parameter's), in the
    parameter's unit."""
    from ...scenario import check_value
    try:
        return check_value(schema_name or name, value * scale if isinstance(value, float) or (
            isinstance(value, int) and not isinstance(value, bool)) else value)
    except InputError as exc:
        raise InputError(f"base.{name}", value, exc.allowed) from None


def parse_study(raw, source: str = "<dict>", source_dir: Path | None = None) -> Study:
    """The study of a dispersion file's mapping, checked (a controlled base's nominal mass is
    the undispersed sample's: study.study_from_dict fills it in)."""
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
        if name == "tension_lag_s" and d.lowest < 0.0:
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
    schema.DISPERSION["scale_study_factors"].within(len(factors), "scale_study.factors (how many)")
    factors = tuple(sorted({errors.non_negative("scale_study.factors", f) for f in factors} | {1.0}))
    scale_samples = errors.integer_at_least(
        "scale_study.samples", ss.get("samples", 100 if base["kind"] == "controlled" else 500), 0)
    # not "survives": a three-body propagation a sample is not worth (minutes each)
    capture = schema.DISPERSION["capture"].check(raw.get("capture", schema.DISPERSION["capture"].default))
    k = schema.DISPERSION["hill_fraction"].within(raw.get("hill_fraction", STABLE_HILL_FRACTION))
    study = Study(base, dispersions, samples, seed, rel, chunk, factors, scale_samples, source, capture, k)
    check_cost(study)
    _size_nominal(base)
    return study


def _material(base: dict, strength: float):
    from ...core import Material

    return Material(strength, base["density_kg_m3"], base["safety_factor"])


def base_flyby(base: dict, values: dict | None = None, tether_mass: float = 0.0):
    """The base case's flyby, with ``values`` (SI, PARAMETERS' base keys) replacing the base's."""
    from ...core import Arrival, Flyby, InitialConditions, TetherSystem

    v = dict(base)
    if values:
        v.update(values)
    arrival = Arrival(v["mu"], errors.positive("v_inf_km_s", v["v_inf_m_s"]),
                      errors.positive("periapsis_km", v["periapsis_m"]))
    system = TetherSystem(v["m1"], v["m2"], v["length_m"], tether_mass)
    ic = InitialConditions(v["theta0"], v["theta_rate0"], v["phi0"], v["phi_rate0"])
    return Flyby.hyperbolic(arrival, system, ic, v["margin_rad"])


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
