"""The report's dispersion section: the Venus optimum under realistic errors.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ... import data
from .chunks import run
from .figures import LABELS, write_outputs
from .study import load_study
from .summary import statistics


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
