"""One sample of a Monte Carlo study: its seeded draws and its flyby, judged (a row of FIELDS).

Sample i draws from ``SeedSequence(seed, spawn_key=(i, stream))`` (the children
``SeedSequence(seed).spawn`` would give), so the result of a sample does not depend on where, with
what else, or in which order it ran. A rigid length is one continuous trajectory (with a fixed
length the libration does not depend on the tether mass, so that one trajectory serves the sizing
too, ``core.size_tether``), released at the minimum of e2 plus the release time error, read on the
dense output; a controlled case flies the scenario's law through the closed loop
(``core.loop.fly_sampled``) with the sample's actuator errors.
"""
from __future__ import annotations

import math

import numpy as np

from ... import data
from ...core import Flyby, InputError, IntegrationError, Material, kernels as K, size_tether, summarize
from ...core.flyby import body_elements, elements_of, run_validity, validity
from ...core.capture import violation
from ...core import actuator as A
from ...core.loop import LOOP_INTEGRATION, LOOP_SLACK, apoapsis_at, fly_sampled, step_timing
from ...core.release import delay_steps
from ...scenario import Scenario, make_release_monitor, make_tension_law
from .dispersions import (PARAMETERS, SCALARS, STREAM_SCALARS, STREAM_TENSION_NOISE, Study,
                          _material, base_flyby)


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


def sample_stream(seed: int, index: int, stream: int) -> np.random.Generator:
    """Sample ``index``'s own generator: SeedSequence(seed).spawn(...)[index], child ``stream``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, stream)))


def noise_seed(seed: int, index: int) -> int:
    """The actuator noise seed of sample ``index`` (the scenario's ``noise_seed`` that flies the
    same noise, core.actuator.step_noise): drawn from the sample's own noise stream."""
    return int(sample_stream(seed, index, STREAM_TENSION_NOISE).integers(0, 2**63 - 1))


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


def _controlled_sample(study: Study, index: int, fb0: Flyby, material: Material, drawn: dict, scales: dict,
                       row: dict, profile=None):
    """The scenario's law flown by the closed loop (core.loop.fly_sampled) with the sample's actuator
    errors and e2 estimate noise; the row from what it recorded."""
    base = study.base
    sc = base["scenario"]
    fb = fb0.with_system(fb0.system.with_tether_mass(base["design_mass_kg"]))
    step = sc["step_s"]
    n = step_timing(fb, step)[2]
    scen = Scenario(sc if profile is None else dict(sc, length_profile=list(profile)), base["scenario_file"])
    noise = None
    d = study.dispersions.get("tension_noise_n")
    if d is not None and d.sigma > 0.0:
        # the scenario's actuator noise (tension_noise_n, noise_seed) with the sample's own seed
        noise = A.step_noise(d.sigma * scales.get("tension_noise_n", 1.0), noise_seed(study.seed, index), n)
    # the release monitor's e2 estimate noise: the scenario's (release_e2_noise, noise_seed) with the
    # sample's own seed, as the suite's release monitor draws it
    d = study.dispersions.get("release_e2_noise")
    e2_noise = 0.0 if d is None else d.sigma * scales.get("release_e2_noise", 1.0)
    monitor = make_release_monitor(Scenario(dict(scen.values, release_e2_noise=e2_noise,
                                                  noise_seed=noise_seed(study.seed, index)), scen.source))
    # the actuator's and the cutter's scenario entries, a sample's draw in place of each
    actuator = {k: drawn.get(k, sc.get(k, 0.0)) for k in ("tension_bias_n", "tension_lag_s", "release_time_s")}
    act = A.vector(actuator["tension_bias_n"], A.lag_alpha(step, actuator["tension_lag_s"]),
                   sc.get("tension_saturation_n", 0.0))
    p_hold = fb.params()
    K.set_mode(p_hold, K.MODE_HELD_TENSION)
    r = fly_sampled(fb, make_tension_law(scen, p_hold), monitor, step, scen.length_profile(fb),
                    sc["rtol"], sc["atol"], act, noise, delay_steps(actuator["release_time_s"], step))
    upto = r.upto
    row.update(e2_min=float(np.min(r.e2[:upto + 1])), length_max_m=float(np.max(r.length[:upto + 1])),
               tension_max_n=float(np.max(r.tension_cm[:upto + 1])), tension_min_n=float(np.min(r.tension_cm[:upto + 1])))
    # eq (30) from the peak tension up to the cut (or over what was flown, when there is none: the tether
    # must hold that too), eq (31) at the longest length reached
    row["required_mass_kg"] = material.density * material.area_for(row["tension_max_n"]) * row["length_max_m"]
    k_rel = r.release
    if k_rel is None:
        row["outcome"] = FAIL_SLACK if r.fault == LOOP_SLACK else FAIL_INTEGRATION if r.fault == LOOP_INTEGRATION \
            else FAIL_NO_RELEASE
        if r.fault == LOOP_INTEGRATION:
            row["required_mass_kg"] = math.nan
        return
    # the closed loop faults (FAIL_SLACK) where the delivered tension reaches <= 0: a released sample had none
    per = elements_of(r.fs[k_rel], r.ys[k_rel], r.p, K.BODY_PAYLOAD)["periapsis_m"]
    v = run_validity(fb, float(r.fs[k_rel]), data.heliocentric(base["planet"]), 0.0, per, row["length_max_m"])
    row.update(outcome=_outcome(v), e2_release=float(r.e2[k_rel]), f_release_deg=math.degrees(r.fs[k_rel]),
               apoapsis_m=float(apoapsis_at(r.fs[k_rel], r.ys[k_rel], r.p)))
