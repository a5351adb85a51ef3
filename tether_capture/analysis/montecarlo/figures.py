"""A Monte Carlo study's files: the table of samples, the summary and the figures.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...core.capture import BOUND_ECCENTRICITY, DESIGN_MARGIN_ECCENTRICITY
from .chunks import Result
from .sample import OK
from .summary import RULE_TEXT, rule_mask


def write_outputs(result: Result, stats: dict, out_dir) -> dict:
    from ...outputs import write_json, write_table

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

    from ...outputs import save_figure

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
