"""Table 4 case 2 with the length capped at 157.7 km: is there a better optimum than the one
optimize-control finds? An independent global search (scipy's differential_evolution on the
penalised objective alone, from a Sobol population over the node box, no SLSQP polish and no
start at the nominal profile) at a large budget, and optionally a denser parametrisation
(more nodes, polished as optimize-control does), each printed beside optimize-control's result.

With --figure DIR it also polishes the case in the node box [0.9, 1.1] under the paper's constraints
(T >= 0.1 N, no reel power cap), and writes capped_case2_constraints.png: both optimal profiles (commanded nodes
against the box, length against the cap, control tension against T > 0, e2 against its target),
which shows the constraints that are active at each.

With --costs it prices each of the project's own constraints beside the paper's: the polish again
with the tension floor (the case's tension_floor_n) at 1 mN and at 1 N (the paper: T > 0), without
the reel power cap (reel_power_cap_w), without the cap clearance (LENGTH_CAP_CLEARANCE_M), and
without the design margin on e2 (the paper's e2 <= 0.995 itself), each J beside the case's.

Run: .venv/bin/python benchmarks/check_capped_case2.py [--evaluations N] [--seed S]
     [--nodes N] [--bounds LO HI] [--margin M] [--tension-floor-n T] [--reel-power-cap-w P]
     [--figure DIR] [--costs]
(the paper's problem, as docs/reproducing.md prices it: --tension-floor-n 0.1 --reel-power-cap-w 0)
Prints one line per search; the machine's load is printed (the wall times scale with it).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CAP_M = 157.7e3


def describe(case, ev):
    from tether_capture.analysis import control as C
    ok = (ev.captured and ev.length_max <= CAP_M and C.within_power_cap(case, ev)
          and ev.tension_min >= case["tension_floor_n"])
    return (f"J = {ev.max_reel_rate:.3f} m/s ({'feasible' if ok else 'NOT feasible'}: e2 {ev.e2_at_release:.6f}, "
            f"length {ev.length_min / 1e3:.2f}-{ev.length_max / 1e3:.4f} km, T >= {ev.tension_min:.2f} N, "
            f"release at {ev.release_true_anomaly * 57.29577951308232:.2f} deg)")


def main():
    import numpy as np
    from scipy import optimize as so

    from tether_capture.analysis import control as C

    ap = argparse.ArgumentParser()
    ap.add_argument("--evaluations", type=int, default=200_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--nodes", type=int, default=0, help="also polish this many nodes (0: skip)")
    ap.add_argument("--bounds", type=float, nargs=2, default=None, help="node box (default: the case file's)")
    ap.add_argument("--margin", type=float, default=None, help="design margin on e2 (default: the case file's)")
    ap.add_argument("--tension-floor-n", type=float, default=None, help="the case's tension_floor_n (default 2 N; "
                                                                       "the paper's T > 0: 0.1)")
    ap.add_argument("--reel-power-cap-w", type=float, default=None, help="the case's reel_power_cap_w (default "
                                                                        "5000 W; the paper's problem: 0, none)")
    ap.add_argument("--figure", default=None, help="write capped_case2_constraints.png into this directory")
    ap.add_argument("--costs", action="store_true", help="the polish with each of our own constraints relaxed")
    a = ap.parse_args()
    base = C.load_case(ROOT / "config" / "control" / "table4_case2.yaml")
    changes = {"length_cap_m": CAP_M, "seed": a.seed, "time_limit_s": 36000.0}
    if a.bounds:
        changes["node_bounds"] = list(a.bounds)
    if a.margin is not None:
        changes["design_margin"] = a.margin
    if a.tension_floor_n is not None:
        changes["tension_floor_n"] = a.tension_floor_n
    if a.reel_power_cap_w is not None:
        changes["reel_power_cap_w"] = a.reel_power_cap_w
    case = C.case_from_dict(dict(base.values, **changes), base.source)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; node box {case.bounds}, "
          f"design margin {case['design_margin']:g}, seed {a.seed}")
    t0 = time.perf_counter()
    res = C.optimize(C.case_from_dict(dict(case.values, optimizer="polish"), base.source))
    print(f"optimize-control's polish ({case['nodes']} nodes): {describe(case, res.best)}; "
          f"{res.evaluations} simulations, {time.perf_counter() - t0:.0f} s")
    if a.figure:
        old = C.case_from_dict(dict(case.values, node_bounds=[0.9, 1.1], optimizer="polish", tension_floor_n=0.1,
                                    reel_power_cap_w=0.0), base.source)
        r_old = C.optimize(old)
        print(f"optimize-control's polish in the node box [0.9, 1.1]: {describe(old, r_old.best)}")
        print(f"wrote {figure(Path(a.figure), ((old, r_old.best), (case, res.best)))}")
    if a.costs:
        costs(C, case, res.best)
    if a.nodes:
        dense = C.case_from_dict(dict(case.values, nodes=a.nodes, optimizer="polish"), base.source)
        t0 = time.perf_counter()
        r = C.optimize(dense)
        print(f"the same polish on {a.nodes} nodes: {describe(dense, r.best)}; {r.evaluations} simulations, "
              f"{time.perf_counter() - t0:.0f} s")
    if a.evaluations <= 0:
        return
    n, lo, hi = case["nodes"], *case.bounds
    best = {"val": np.inf, "ev": None, "n": 0}

    def f(x):
        ev = C.evaluate(case, x)
        v = C.penalised(case, ev)
        best["n"] += 1
        if v < best["val"]:
            best["val"], best["ev"] = v, ev
        return v

    t0 = time.perf_counter()
    pop = 10
    gens = max(1, a.evaluations // (pop * n) - 1)
    so.differential_evolution(f, [(lo, hi)] * n, seed=a.seed, maxiter=gens, popsize=pop, tol=0, polish=False,
                              init="sobol", mutation=(0.5, 1.0), recombination=0.9)
    print(f"differential_evolution alone, {best['n']} simulations: {describe(case, best['ev'])}; "
          f"{time.perf_counter() - t0:.0f} s")


def costs(C, case, best):
    """What each constraint of ours costs: the polish with it relaxed (the cap clearance, a module
    constant, restored after; the others are case values)."""
    polish = C.case_from_dict(dict(case.values, optimizer="polish"), case.source)
    clearance = C.LENGTH_CAP_CLEARANCE_M
    variants = (("tension floor 1 mN", {}, {"tension_floor_n": 1e-3}),
                ("tension floor 1 N", {}, {"tension_floor_n": 1.0}),
                ("no reel power cap", {}, {"reel_power_cap_w": 0.0}),
                ("no cap clearance", {"LENGTH_CAP_CLEARANCE_M": 0.0}, {}),
                ("no design margin (e2 <= 0.995)", {}, {"design_margin": 0.0}))
    print(f"the case: tension floor {case['tension_floor_n']:g} N, reel power cap {case['reel_power_cap_w']:g} W, "
          f"cap clearance {clearance:g} m, design margin {case['design_margin']:g}: J = {best.max_reel_rate:.4f} m/s")
    for label, consts, changes in variants:
        try:
            for k, v in consts.items():
                setattr(C, k, v)
            c = C.case_from_dict(dict(polish.values, **changes), case.source) if changes else polish
            ev = C.optimize(c).best
        finally:
            C.LENGTH_CAP_CLEARANCE_M = clearance
        print(f"  {label}: J = {ev.max_reel_rate:.4f} m/s ({ev.max_reel_rate - best.max_reel_rate:+.4f}); "
              f"{describe(c, ev)}")


def figure(out: Path, runs) -> Path:
    """Commanded nodes, length, control tension and e2 of each (case, best evaluation), up to release."""
    import math

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from tether_capture.analysis import control as C

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(4, 1, figsize=(8, 11), sharex=True)
    for (case, ev), colour in zip(runs, ("C3", "C0")):
        h = C.histories(case, ev.node_values)["controlled"]
        fb = case.flyby(ev.node_values)
        nf = np.degrees(fb.nodes()[0])
        f_rel = math.degrees(ev.release_true_anomaly)
        upto = h["f_deg"] <= f_rel
        lo, hi = case.bounds
        label = f"node box [{lo:g}, {hi:g}]: J = {ev.max_reel_rate:.2f} m/s"
        L = case["tether_length_m"]
        axes[0].plot(nf, np.asarray(ev.node_values) * L / 1e3, colour + "o-", ms=3, label=label)
        axes[0].axhline(lo * L / 1e3, color=colour, ls=":", lw=0.8)
        axes[1].plot(h["f_deg"][upto], h["length"][upto] / 1e3, colour + "-", label=label)
        axes[2].plot(h["f_deg"][upto], h["tension"][upto], colour + "-", label=label)
        axes[3].plot(h["f_deg"][upto], h["e2"][upto], colour + "-", label=label)
        for ax in axes:
            ax.axvline(f_rel, color=colour, ls="--", lw=0.7)
    axes[0].axhline(CAP_M / 1e3, color="k", lw=0.8, label="cap 157.7 km")
    axes[1].axhline(CAP_M / 1e3, color="k", lw=0.8, label="cap 157.7 km")
    axes[2].axhline(0.0, color="k", lw=0.8, label="T > 0")
    axes[3].axhline(runs[0][0]["capture_eccentricity"], color="k", lw=0.8, label="e2 = 0.995")
    axes[3].set_ylim(0.99, 1.02)
    axes[0].set_ylabel("commanded length at the nodes [km]\n(dotted: the box's lower bound)")
    axes[1].set_ylabel("tether length [km]")
    axes[2].set_ylabel("control tension [N]")
    axes[3].set_ylabel("payload eccentricity e2")
    axes[3].set_xlabel("true anomaly [deg] (dashed: release)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Table 4 case 2, length capped at 157.7 km: the best profiles up to release and their active "
                 "constraints", fontsize=10)
    fig.tight_layout()
    path = out / "capped_case2_constraints.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
