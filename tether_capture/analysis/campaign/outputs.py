"""A campaign's files: a table per controller, the paired differences, the scorecards (JSON),
the figures beside them, and the worst and failed samples kept as bags (flown again with the
suite's recorder: a lockstep run is the same run again, which the bag's release confirms).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..montecarlo import LABELS, _clean, wilson_interval
from .chunks import Result
from .plan import sample_scenario
from .sample import run_sample
from .scorecard import PAIRED, worst_order

BINS = 8


def write_outputs(res: Result, cards: dict, pair: dict | None, out_dir, bags: list | None = None,
                  with_figures: bool = True) -> dict:
    from ...outputs import write_json, write_table

    out_dir = Path(out_dir)
    files = {"tables": [str(write_table(out_dir / f"samples_{name}.csv", t)) for name, t in res.tables.items()]}
    if pair is not None:
        a, b = (res.tables[k] for k in (pair["first"], pair["second"]))
        diffs = {"sample": a["sample"]}
        diffs.update({f"d_{k}": b[k] - a[k] for k in PAIRED})
        files["tables"].append(str(write_table(out_dir / "paired.csv", diffs)))
    files["figures"] = figures(res, cards, pair, out_dir) if with_figures else []
    files["bags"] = list(bags or [])
    files["summary"] = str(out_dir / "summary.json")
    write_json(out_dir / "summary.json", _clean({"campaign": res.campaign.source, "samples": res.campaign.study.samples,
                                                 "seed": res.campaign.study.seed, "wall_s": res.wall_s,
                                                 "scorecards": cards, "paired": pair, "files": files}))
    return files


def keep_bags(res: Result, out_dir, storage: str = "mcap") -> list:
    """Each controller's worst ``bags`` samples and its failed ones (``max_bags`` in all), flown
    again with the recorder into ``out_dir/bags/<controller>_<sample>``; [{controller, sample,
    bag, release_step, same_as_table}]."""
    from ... import bag as bagmod
    from ...ros.nodes.recorder import RecorderNode

    c = res.campaign
    kept = []
    for ctl in c.controllers:
        t = res.tables[ctl.name]
        order = worst_order(t)
        flown = [i for i in order if t["invalid"][i] != 1.0]
        chosen = flown[:c.bags] + [i for i in flown if t["captured"][i] != 1.0]
        chosen = list(dict.fromkeys(int(i) for i in chosen))[:c.max_bags]
        for i in chosen:
            index = int(t["sample"][i])
            path = Path(out_dir) / "bags" / f"{ctl.name}_{index:06d}"
            if path.exists():       # kept by an earlier run of the same campaign (chunks are its own)
                import shutil
                shutil.rmtree(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            scen, _ = sample_scenario(c, index)
            options = {"builtin_controller": ctl.builtin, "campaign": c.source, "controller": ctl.name,
                       "sample": index, "seed": c.study.seed}

            def recorder(ctx, path=path, scen=scen, options=options):
                return RecorderNode(str(path), scenario_yaml=bagmod.scenario_yaml_text(scen), storage=storage,
                                    run_options=options, context=ctx)
            row = run_sample(c, index, ctl, extra_nodes=[recorder])
            same = all((row[k] == t[k][i]) or (math.isnan(row[k]) and math.isnan(t[k][i]))
                       for k in ("release_step", "e2_release", "tension_max_n"))
            kept.append({"controller": ctl.name, "sample": index, "bag": str(path),
                         "captured": bool(row["captured"] == 1.0), "release_step": row["release_step"],
                         "same_as_table": bool(same)})
    return kept


def figures(res: Result, cards: dict, pair: dict | None, out_dir: Path) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ...outputs import save_figure

    c = res.campaign
    files = []
    names = list(res.tables)
    dispersed = [k for k, d in c.study.dispersions.items()
                 if f"x_{k}" in next(iter(res.tables.values())) and not (d.kind == "normal" and d.sigma == 0.0)
                 and np.isfinite(next(iter(res.tables.values()))[f"x_{k}"]).any()]
    if dispersed:
        cols = min(3, len(dispersed))
        rows = int(math.ceil(len(dispersed) / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), squeeze=False)
        for ax, name in zip(axes.flat, dispersed):
            for j, ctl in enumerate(names):
                t = res.tables[ctl]
                x = t[f"x_{name}"]
                edges = np.unique(np.quantile(x, np.linspace(0, 1, BINS + 1)))
                if len(edges) < 2:
                    continue
                which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
                mid, frac, lo, hi = [], [], [], []
                for b in range(len(edges) - 1):
                    sel = which == b
                    n = int(sel.sum())
                    if not n:
                        continue
                    k = int(np.sum(t["captured"][sel] == 1.0))
                    w = wilson_interval(k, n)
                    mid.append(float(np.mean(x[sel])))
                    frac.append(k / n)
                    lo.append(k / n - w[0])
                    hi.append(w[1] - k / n)
                ax.errorbar(mid, frac, yerr=np.clip([lo, hi], 0, None), marker="o", ms=3, capsize=2,
                            label=ctl, alpha=0.8, color=f"C{j}")
            ax.set_xlabel(LABELS.get(name, name))
            ax.set_ylim(-0.02, 1.02)
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(dispersed):]:
            ax.set_visible(False)
        axes[0][0].set_ylabel("captured fraction (95 % Wilson)")
        axes[0][0].legend(fontsize=8)
        fig.suptitle(f"capture against each dispersion ({c.study.samples} samples, {BINS} quantile bins)", fontsize=10)
        fig.tight_layout()
        files.append(str(save_figure(fig, out_dir / "capture_vs_dispersion.png")))
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    allj = np.concatenate([res.tables[n]["reel_rate_j_m_s"] for n in names])
    allj = allj[np.isfinite(allj)]
    if len(allj):
        bins = np.linspace(allj.min(), allj.max() + 1e-12, max(10, min(60, int(math.sqrt(len(allj))) * 2)))
        for j, ctl in enumerate(names):
            x = res.tables[ctl]["reel_rate_j_m_s"]
            ax.hist(x[np.isfinite(x)], bins=bins, alpha=0.55, color=f"C{j}", label=ctl)
    ax.set_xlabel("J = max |dl/dt| up to the release [m/s]")
    ax.set_ylabel("samples")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    files.append(str(save_figure(fig, out_dir / "reel_rate_histogram.png")))
    plt.close(fig)

    if pair is not None:
        fig, axes = plt.subplots(1, len(PAIRED), figsize=(3.6 * len(PAIRED), 3.3))
        a, b = (res.tables[k] for k in (pair["first"], pair["second"]))
        for ax, key in zip(axes, PAIRED):
            d = b[key] - a[key]
            d = d[np.isfinite(d)]
            if len(d):
                ax.hist(d, bins=max(10, min(50, int(math.sqrt(len(d))) * 2)), color="C2", alpha=0.8)
            ax.axvline(0.0, color="k", lw=0.8)
            ax.set_xlabel(f"Δ {key}")
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("samples")
        fig.suptitle(f"paired differences: {pair['second']} - {pair['first']}", fontsize=10)
        fig.tight_layout()
        files.append(str(save_figure(fig, out_dir / "paired_differences.png")))
        plt.close(fig)
    return files
