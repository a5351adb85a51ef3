"""A campaign's scorecard per controller and the paired comparison of two controllers.

Captured is the suite's own verdict (core.capture through the stepper: e2 at release below the
scenario's capture_eccentricity, in a valid run); its interval is the Monte Carlo's Wilson
interval. The paired differences are per sample (the same seed, so the same draws, for both
controllers), their mean with a Student-t 95 % interval.
"""
from __future__ import annotations

import math

import numpy as np

from ...core.stepper import FAULT_NAMES
from ..montecarlo.summary import _quantiles, wilson_interval
from .chunks import Result
from .sample import FAULT_KINDS

PAIRED = ("e2_release", "reel_rate_j_m_s", "tension_max_n", "release_time_s")
WORST_KEY = "e2_release"       # the worst samples: no release first, then the largest e2 at release


def _finite(x):
    x = np.asarray(x, float)
    return x[np.isfinite(x)]


def _stat(x) -> dict:
    f = _finite(x)
    out = {"mean": float(np.mean(f)) if len(f) else None, "max": float(np.max(f)) if len(f) else None}
    out.update(_quantiles(f))
    return out


def worst_order(table: dict) -> np.ndarray:
    """Sample positions, worst first: not captured, then by e2 at release (a missing release worst)."""
    e2 = np.where(np.isfinite(table[WORST_KEY]), table[WORST_KEY], np.inf)
    return np.lexsort((-e2, table["captured"]))


def scorecard(c, name: str, t: dict) -> dict:
    n = len(t["sample"])
    cap = int(np.sum(t["captured"] == 1.0))
    ratio = t["tension_max_n"] / t["break_load_n"]
    end_faults = {}
    for code in np.unique(t["fault"][np.isfinite(t["fault"])]).astype(int):
        if code:
            end_faults[FAULT_NAMES.get(int(code), str(code))] = int(np.sum(t["fault"] == code))
    fired = {k: int(np.sum(np.isfinite(t[f"fired_{k}"]))) for k in FAULT_KINDS if np.isfinite(t[f"fired_{k}"]).any()}
    failed = [int(s) for s in t["sample"][(t["captured"] != 1.0) & (t["invalid"] != 1.0)]]
    return {
        "controller": name, "samples": n, "captured": cap, "captured_fraction": cap / n if n else None,
        "captured_ci95": wilson_interval(cap, n), "interval_method": "wilson",
        "capture_rule": f"e2 < capture_eccentricity = {c.study.base['scenario']['capture_eccentricity']:g} "
                        "at release, in a valid run (core.capture)",
        "released": int(np.sum(t["released"] == 1.0)), "invalid": int(np.sum(t["invalid"] == 1.0)),
        "reel_rate_j_m_s": _stat(t["reel_rate_j_m_s"]),
        "tension_max_n": _stat(t["tension_max_n"]), "break_load_n": _stat(t["break_load_n"]),
        "peak_over_break_load": _stat(ratio), "over_break_load": int(np.sum(ratio >= 1.0)),
        "slack_time_s": _stat(t["slack_time_s"]),
        "release_timing_error_s": _stat(t["release_timing_error_s"]),
        "e2_release": _stat(t["e2_release"]),
        "deadline_misses": int(np.nansum(t["deadline_misses"])),
        "stale_commands": int(np.nansum(t["stale_commands"])),
        "faults_fired": fired, "run_faults": end_faults,
        "failed_samples": failed[:20], "failed": len(failed),
        "worst_samples": [int(t["sample"][i]) for i in worst_order(t)[:5]],
    }


def scorecards(res: Result) -> dict:
    return {name: scorecard(res.campaign, name, t) for name, t in res.tables.items()}


def paired(res: Result) -> dict | None:
    """Second controller minus the first, sample for sample: each difference's mean and 95 %
    interval (Student t), its largest magnitude, and the samples where the verdicts differ."""
    names = list(res.tables)
    if len(names) != 2:
        return None
    from scipy.stats import t as student

    a, b = (res.tables[k] for k in names)
    out = {"first": names[0], "second": names[1], "differences": {}}
    for key in PAIRED:
        d = b[key] - a[key]
        both = np.isfinite(a[key]) & np.isfinite(b[key])
        dd = d[both]
        m = len(dd)
        mean = float(np.mean(dd)) if m else None
        half = float(student.ppf(0.975, m - 1) * np.std(dd, ddof=1) / math.sqrt(m)) if m > 1 else None
        out["differences"][key] = {
            "pairs": m, "mean": mean, "ci95": None if half is None else [mean - half, mean + half],
            "max_abs": float(np.max(np.abs(dd))) if m else None,
            "zero_pairs": int(np.sum(dd == 0.0)),
            "one_side_only": int(np.sum(np.isfinite(a[key]) != np.isfinite(b[key])))}
    out["verdict_differs"] = [int(s) for s, x, y in zip(a["sample"], a["captured"], b["captured"]) if x != y]
    out["release_step_differs"] = int(np.sum(~((a["release_step"] == b["release_step"])
                                                | (np.isnan(a["release_step"]) & np.isnan(b["release_step"])))))
    return out


def _pct(x):
    return "n/a" if x is None else f"{100 * x:.1f} %"


def _num(x, fmt):
    return "n/a" if x is None else format(x, fmt)


def summary_text(cards: dict, pair: dict | None, files: dict) -> str:
    lines = []
    for name, s in cards.items():
        lo, hi = s["captured_ci95"]
        lines.append(f"{name}: {s['samples']} samples, captured {s['captured']} ({_pct(s['captured_fraction'])}, "
                     f"95 % Wilson {100 * lo:.1f}-{100 * hi:.1f} %); J p50 {_num(s['reel_rate_j_m_s']['p50'], '.3f')} "
                     f"max {_num(s['reel_rate_j_m_s']['max'], '.3f')} m/s; peak tension max "
                     f"{_num(s['tension_max_n']['max'], '.1f')} N ({_num(s['peak_over_break_load']['max'], '.3f')} "
                     f"of the break load); slack {_num(s['slack_time_s']['mean'], '.1f')} s mean; release timing "
                     f"error p50 {_num(s['release_timing_error_s']['p50'], '.1f')} s; deadline misses "
                     f"{s['deadline_misses']}")
        if s["faults_fired"] or s["run_faults"]:
            lines.append("  faults: " + ", ".join(f"{k} fired in {v}" for k, v in s["faults_fired"].items())
                         + ("; " if s["faults_fired"] and s["run_faults"] else "")
                         + ", ".join(f"{k} ended {v}" for k, v in s["run_faults"].items()))
    if pair:
        lines.append(f"paired ({pair['second']} - {pair['first']}), mean [95 %], largest |d|:")
        for key, d in pair["differences"].items():
            ci = "n/a" if d["ci95"] is None else f"[{d['ci95'][0]:.3g}, {d['ci95'][1]:.3g}]"
            lines.append(f"  {key}: {_num(d['mean'], '.3g')} {ci}, {_num(d['max_abs'], '.3g')} "
                         f"({d['zero_pairs']} of {d['pairs']} pairs exactly equal)")
        lines.append(f"  verdicts differ in {len(pair['verdict_differs'])} samples, release steps in "
                     f"{pair['release_step_differs']}")
    lines.append(f"  wrote {', '.join(files.get('tables', []))}, {files.get('summary')}"
                 + (f", {len(files.get('figures', []))} figures" if files.get("figures") else "")
                 + (f", {len(files.get('bags', []))} bags" if files.get("bags") else ""))
    return "\n".join(lines)
