"""A Monte Carlo study's statistics: the capture probability (with its 95 % Wilson interval), the
design margin fraction, quantiles of e2 and of the peak tension, the tether mass that holds the
peak tension in a given fraction of the samples, and each dispersion's influence on e2.
"""
from __future__ import annotations

import math

import numpy as np

from ... import data
from ...core.capture import (BOUND_ECCENTRICITY, DESIGN_MARGIN_ECCENTRICITY, STABLE_HILL_FRACTION, is_captured,
                             meets_design_margin)
from ...core.hill import apoapsis_over_hill
from .chunks import Result
from .dispersions import PARAMETERS, Study
from .sample import OK, REASONS


Z95 = 1.959963984540054          # two-sided 95 % normal quantile (Wilson score interval)


INTERVAL_METHOD = "wilson"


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
