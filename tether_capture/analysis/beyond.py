"""Beyond the paper: is the capture real?

- ``stable_rows``: Table 3 beside the optimum under ``--capture stable`` (apoapsis at most
  k Hill radii), with apoapsis / Hill radius for both.
- ``threebody_check``: the released payload propagated in the Sun-planet circular restricted
  three-body problem (core/threebody.py) for a stated number of its orbits, over several
  orientations of the flyby plane's apse line against the Sun; figures.
- ``hill_section``: the report's section (called from analysis/report.py).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import data
from ..core import size_tether
from ..core.capture import STABLE_HILL_FRACTION, is_stable
from ..core.threebody import DEFAULT_ORBITS, survival_of
from ..outputs import ensure_writable_dir, save_figure, write_json
from . import search as S
from .survival import (DEFAULT_ORIENTATIONS, MAX_ORBITS, MAX_ORBITS_IN_ALL, MAX_ORIENTATIONS,  # noqa: F401
                       _checked_counts, released_payload, survival_for, survival_runs, survives_at)

def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def stable_rows(grid, tables: dict, k: float = STABLE_HILL_FRACTION) -> list:
    """Per planet: Table 3 (margin rule) and the stable-capture optimum, each with apoapsis / r_H."""
    margin = {r["planet"]: r for r in S.summary(grid, tables, "margin", k)}
    stable = {r["planet"]: r for r in S.summary(grid, tables, "stable", k)}
    return [{"planet": p, "margin": margin[p], "stable": stable[p]} for p in tables]


def threebody_check(planet: str, theta0_deg: float, rate_deg_s: float, orbits: float = DEFAULT_ORBITS,
                    orientations: int = DEFAULT_ORIENTATIONS, k: float = STABLE_HILL_FRACTION) -> dict:
    """Propagate the released payload for ``orbits`` two-body periods in ``orientations`` evenly
    spaced rotations of the flyby plane (prograde, in the planet's orbital plane); the first is the
    Hohmann-arrival orientation. Each orientation says whether the payload is ``stable`` (the rule:
    apoapsis at release within k r_H, the same for all) and whether it ``survives`` (bound for the
    whole span: neither escaped nor below surface + margin)."""
    _checked_counts(orbits, orientations)   # before the sizing
    sizing, el = released_payload(planet, theta0_deg, rate_deg_s)
    helio = data.heliocentric(planet)
    runs = survival_runs(planet, el, orbits, orientations)
    survival = survival_of(runs, orbits)
    q = el["apoapsis_m"] / helio.hill_radius if math.isfinite(el["apoapsis_m"]) else math.inf
    stable = is_stable(sizing.e2_min, q, k)
    return {"planet": planet, "theta0_deg": theta0_deg, "rate0_deg_s": rate_deg_s,
            "tether_mass_kg": sizing.tether_mass, "e2_min": sizing.e2_min,
            "apoapsis_hill": q if math.isfinite(q) else None,
            "orbits": orbits, "orientations": survival.orientations,
            "escaped": survival.escaped, "impacted": survival.impacted,
            "bound": survival.orientations - survival.escaped - survival.impacted,
            "stable": stable, "survives": survival.survives, "hill_fraction": k,
            "clearance_radius_km": helio.clearance_radius / 1e3,
            "max_distance_hill": max(pr.max_distance for _, pr in runs) / helio.hill_radius,
            "jacobi_drift_max": max(pr.jacobi_drift for _, pr in runs),
            "runs": [dict(pr.as_dict(), rotation_from_hohmann_deg=d, stable=stable, survives=pr.stays_bound)
                     for d, pr in runs],
            "_propagations": runs}


def threebody_figures(checks: list, out_dir) -> list:
    """Per check: the Hohmann-orientation path in the rotating frame (Hill units) and the
    distance against time for every orientation."""
    plt = _plt()
    out = ensure_writable_dir(Path(out_dir), "out")
    files = []
    for c in checks:
        rh = data.hill_radius(c["planet"])
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5.2))
        _, pr0 = c["_propagations"][0]
        t = np.linspace(0, 2 * np.pi, 361)
        a1.plot(np.cos(t), np.sin(t), "k--", lw=0.8, label="Hill radius")
        a1.plot(STABLE_HILL_FRACTION * np.cos(t), STABLE_HILL_FRACTION * np.sin(t), "g:", lw=0.8,
                label=f"{STABLE_HILL_FRACTION:g} Hill radius")
        a1.plot(pr0.position[:, 0] / rh, pr0.position[:, 1] / rh, lw=0.8, label=f"payload ({pr0.outcome})")
        a1.plot(0, 0, "o", color="tab:orange", ms=4)
        lim = max(1.4, min(3.2, float(np.max(np.abs(pr0.position[:, :2])) / rh) * 1.1))
        a1.annotate("Sun", xy=(-lim, 0), xytext=(-0.8 * lim, -0.12 * lim), arrowprops={"arrowstyle": "->"})
        a1.set_xlim(-lim, lim)
        a1.set_ylim(-lim, lim)
        a1.set_aspect("equal")
        a1.set_xlabel("x / r_H (rotating frame, Sun at -x)")
        a1.set_ylabel("y / r_H")
        a1.legend(loc="upper right", fontsize=8)
        a1.set_title("Hohmann-arrival orientation")
        for d, pr in c["_propagations"]:
            style = {"escaped": "-", "impacted": "--", "bound": "-"}[pr.outcome]
            r = np.linalg.norm(pr.position, axis=1) / rh
            a2.plot(pr.t / 86400.0, r, style, lw=0.8, label=f"+{d:.0f}°: {pr.outcome}")
        a2.axhline(1.0, color="k", ls="--", lw=0.8)
        a2.axhline(STABLE_HILL_FRACTION, color="g", ls=":", lw=0.8)
        a2.set_yscale("log")
        a2.set_xlabel("days after release")
        a2.set_ylabel("distance from the planet / r_H")
        a2.set_title(f"{c['orientations']} apse-line orientations, {c['orbits']:g} orbits")
        a2.legend(fontsize=6, ncol=2, loc="lower left")
        apo = "unbound" if c["apoapsis_hill"] is None else f"{c['apoapsis_hill']:.2f}"
        fig.suptitle(f"{c['planet'].capitalize()} θ0 = {c['theta0_deg']:g}°, θ̇0 = {c['rate0_deg_s']:g} deg/s: "
                     f"e2 = {c['e2_min']:.4f}, apoapsis {apo} r_H — escaped {c['escaped']}, impacted "
                     f"{c['impacted']}, bound {c['bound']} of {c['orientations']}")
        path = out / f"threebody_{c['planet']}_{c['theta0_deg']:g}_{c['rate0_deg_s']:g}.png"
        files.append(str(save_figure(fig, path)))
        plt.close(fig)
    return files


def public(check: dict) -> dict:
    """The check without its in-memory propagations (JSON-safe)."""
    return {k: v for k, v in check.items() if not k.startswith("_")}


def run_threebody(planet, theta0_deg, rate_deg_s, out_dir, orbits=DEFAULT_ORBITS,
                  orientations=DEFAULT_ORIENTATIONS) -> dict:
    c = threebody_check(planet, theta0_deg, rate_deg_s, orbits, orientations)
    fig = threebody_figures([c], out_dir)[0]
    res = dict(public(c), figure=fig)
    res["summary_file"] = str(write_json(Path(out_dir) / f"threebody_{planet}.json", res))
    return res


def _ratio(q) -> str:
    return "unbound" if q is None else f"{q:.2f}"


def hill_section(rep, grid, tables: dict, work: Path, quick: bool = False) -> dict:
    """The report's 'stability against the Sun' section: a Table 3 beside the stable-capture
    optimum, and the three-body check of Venus' Table 3 design against a stable design."""
    rows = stable_rows(grid, tables)
    body = []
    for r in rows:
        m, s = r["margin"], r["stable"]
        hill = m["hill_radius_m"] / 1e9
        left = [f"{m['theta0_deg']:.0f}", f"{m['rate0_deg_s']:.2f}", f"{m['tether_mass_kg']:.1f}",
                f"{m['e2_min']:.5f}", _ratio(m["apoapsis_hill"])] if m["tether_mass_kg"] is not None else ["-"] * 5
        if s["tether_mass_kg"] is None:
            right = ["none on the grid", "", "", "", ""]
        else:
            right = [f"{s['theta0_deg']:.0f}", f"{s['rate0_deg_s']:.2f}", f"{s['tether_mass_kg']:.1f}",
                     f"{s['e2_min']:.5f}", _ratio(s["apoapsis_hill"])]
        body.append([r["planet"], f"{hill:.3f}"] + left + right)
    rep.table(["planet", "r_H 10⁶ km", "θ0 (e2<0.995)", "θ̇0", "mt kg", "e2", "apo / r_H",
               f"θ0 (stable, apo ≤ {STABLE_HILL_FRACTION:g} r_H)", "θ̇0", "mt kg", "e2", "apo / r_H"], body)
    rep.p(f"Left: Table 3's rule (min e2 < 0.995). Right: the optimum on the same grid under `--capture stable` "
          f"(bound, and the apoapsis at the release at most k = {STABLE_HILL_FRACTION:g} Hill radii; "
          "prograde stability limit of Hamilton & Burns 1991). At Venus, Earth and Mars the Table 3 payload's "
          "apoapsis lies beyond the Hill sphere; at the giant planets the Hill sphere is large and the stable "
          "rule can be looser than e2 < 0.995.")
    orbits = 3 if quick else DEFAULT_ORBITS
    n_or = 4 if quick else DEFAULT_ORIENTATIONS
    v = {r["planet"]: r for r in rows}["venus"]
    designs = [("venus", v["margin"]["theta0_deg"], v["margin"]["rate0_deg_s"])]
    if v["stable"]["tether_mass_kg"] is not None:
        designs.append(("venus", v["stable"]["theta0_deg"], v["stable"]["rate0_deg_s"]))
    checks = [threebody_check(p, th, r, orbits, n_or) for p, th, r in designs]
    figs = threebody_figures(checks, work / "threebody")
    trows = []
    for c in checks:
        trows.append([c["planet"], f"{c['theta0_deg']:g}", f"{c['rate0_deg_s']:g}", _ratio(c["apoapsis_hill"]),
                      f"{c['orbits']:g}", f"{c['escaped']}/{c['orientations']}", f"{c['impacted']}/{c['orientations']}",
                      f"{c['bound']}/{c['orientations']}", f"{c['max_distance_hill']:.2f}",
                      f"{c['jacobi_drift_max']:.1e}"])
    rep.table(["planet", "θ0", "θ̇0", "apo / r_H", "orbits", "escaped", "hit the planet", "bound throughout",
               "max distance / r_H", "Jacobi drift"], trows)
    rep.p("Sun-planet circular restricted three-body problem, payload released at min e2, flyby in the "
          "planet's orbital plane and prograde; orientations: the Hohmann arrival's apse line, then turned in "
          f"{360 / n_or:g}° steps. 'orbits' counts two-body periods of the released orbit.")
    for c, f in zip(checks, figs):
        rep.fig(f, f"Three-body check, {c['planet']} θ0 = {c['theta0_deg']:g}°, θ̇0 = {c['rate0_deg_s']:g} deg/s: "
                f"escaped in {c['escaped']} of {c['orientations']} orientations", Path(f).name)
    return {"rows": rows, "threebody": [public(c) for c in checks]}


# --- the elastic tether: margin against E, snap-start overshoot ---------------------------
def elastic_rows(planet: str = "venus", theta0_deg: float = 95.0, rate_deg_s: float = 0.16,
                 youngs_gpa=(50.0, 100.0, 150.0), segments: int | None = 8) -> dict:
    """Min e2 and peak tension of the Table 3 tether (rigid sizing's mass) for each E, settled
    and slack starts; with ``segments`` the lumped-mass chain's min e2 beside the dumbbell's."""
    from ..core.elastic import Elasticity, simulate_elastic
    from ..core.lumped import simulate_lumped
    from ..core.capture import DESIGN_MARGIN_ECCENTRICITY

    ps = data.paper_system()
    fb = data.paper_flyby(planet, math.radians(theta0_deg), math.radians(rate_deg_s))
    rigid = size_tether(fb, ps.material)
    rows = []
    for e in youngs_gpa:
        row = {"young_gpa": e}
        for start in ("settled", "slack"):
            el = Elasticity(e * 1e9, start=start)
            r = simulate_elastic(fb, ps.material, el, tether_mass=rigid.tether_mass)
            row[start] = {"e2_min": r.e2_min, "e2_rise": r.e2_min - rigid.e2_min,
                          "margin_left": DESIGN_MARGIN_ECCENTRICITY - r.e2_min,
                          "tension_cm_max_n": r.tension_cm_max, "spring_tension_max_n": r.spring_tension_max,
                          "tension_eq29_max_n": r.tension_max, "break_load_n": r.break_load,
                          "strain_max": r.strain_max}
            if segments:
                c = simulate_lumped(fb, ps.material, el, segments, tether_mass=rigid.tether_mass)
                row[start]["lumped_e2_min"] = c.e2_min
                row[start]["lumped_tension_max_n"] = c.tension_max
        rows.append(row)
    return {"planet": planet, "rigid_e2_min": rigid.e2_min, "rigid_tension_max_n": rigid.tension_max,
            "tether_mass_kg": rigid.tether_mass, "margin_rigid": DESIGN_MARGIN_ECCENTRICITY - rigid.e2_min,
            "segments": segments, "rows": rows}


SNAP_DAMPING_RATIOS = (0.0, 0.001, 0.002, 0.005, 0.01)


def snap_rows(planet: str = "venus", theta0_deg: float = 95.0, rate_deg_s: float = 0.16, young_gpa: float = 100.0,
              damping_ratios=SNAP_DAMPING_RATIOS, tabulated: str = "unstretched", segments: int = 20) -> dict:
    """The slack-start snap's peak tension against the damping ratio, the dumbbell's and the lumped
    chain's, for the Table 3 tether (the rigid sizing's mass). The damping of a fibre tether is not
    known to a factor of ten, so the design load is the undamped peak (the larger of the two models'),
    and the break-load verdict is taken from it."""
    from ..core.elastic import Elasticity, simulate_elastic
    from ..core.lumped import simulate_lumped

    ps = data.paper_system()
    fb = data.paper_flyby(planet, math.radians(theta0_deg), math.radians(rate_deg_s))
    rigid = size_tether(fb, ps.material)
    rows = []
    for z in damping_ratios:
        el = Elasticity(young_gpa * 1e9, z, tabulated, "slack")
        r = simulate_elastic(fb, ps.material, el, tether_mass=rigid.tether_mass)
        row = {"damping_ratio": z, "dumbbell_peak_n": r.tension_cm_max, "break_load_n": r.break_load}
        if segments:
            row["chain_peak_n"] = simulate_lumped(fb, ps.material, el, segments, tether_mass=rigid.tether_mass).tension_max
        rows.append(row)
    undamped = [r for r in rows if r["damping_ratio"] == 0.0]
    design = max(undamped[0]["dumbbell_peak_n"], undamped[0].get("chain_peak_n", 0.0)) if undamped else None
    brk = rows[0]["break_load_n"]
    return {"planet": planet, "young_gpa": young_gpa, "tabulated": tabulated, "segments": segments,
            "tether_mass_kg": rigid.tether_mass, "rows": rows, "design_load_n": design, "break_load_n": brk,
            "holds": design is not None and design < brk}


def elastic_section(rep, quick: bool = False, work: Path | None = None) -> dict:
    """The report's elastic-tether section: the margin against E and the snap-start overshoot;
    with ``work`` also the settled start's excess over eq (29) against the quasi-static lag."""
    res = elastic_rows(segments=4 if quick else 8)
    body = []
    for r in res["rows"]:
        s, k = r["settled"], r["slack"]
        body.append([f"{r['young_gpa']:g}", f"{s['strain_max'] * 100:.2f}", f"{s['e2_min']:.5f}",
                     f"{s['e2_rise']:+.2e}", f"{s['margin_left']:+.5f}",
                     f"{s.get('lumped_e2_min', float('nan')):.6f}",
                     f"{s.get('lumped_e2_min', float('nan')) - s['e2_min']:+.1e}", f"{s['tension_cm_max_n']:.0f}",
                     f"{k['tension_cm_max_n']:.0f}", f"{k.get('lumped_tension_max_n', float('nan')):.0f}",
                     f"{k['break_load_n']:.0f}",
                     mark(max(k["tension_cm_max_n"], k.get("lumped_tension_max_n", 0.0)) < k["break_load_n"])])
    n = res["segments"]
    rep.table(["E GPa", "max strain %", "min e2 (settled)", "rise vs rigid", "margin to 0.995",
               f"min e2, {n}-segment chain", "chain − dumbbell", "peak T N (settled)", "peak T N (slack start)",
               f"slack start, {n}-segment chain", "break load N", "slack start survives"], body)
    rep.p(f"Venus Table 3 design ({res['tether_mass_kg']:.1f} kg, rigid min e2 {res['rigid_e2_min']:.5f}, margin "
          f"{res['margin_rigid']:.5f}, eq (29) peak {res['rigid_tension_max_n']:.0f} N). Eqs (13)-(15) with "
          "T = EA(l/l0 − 1) + damping (ζ = 0.001) and the coefficients of a tether strained in place (Φ2 = Φ4 = 1, "
          "Φ3 = 0, axial mass m*: eq (15)'s own describe a tether deployed from m1), the tabulated 100 km read as "
          "the settled (stretched) length at the start. Peak T: at the centre of mass (eq 29 with the axial "
          "inertia). A slack start (l = l0, no tension) snaps taut and rings with the start tension's amplitude: "
          "its peak against the break load σA, the dumbbell's and the lumped chain's (which resolves the snap's "
          "wave).")
    if work is not None:
        lag = axial_lag_rows()
        rep.table(["E GPa", "axial period s", "peak T at the centre N", "peak eq (29) N", "excess", "−T̈/(ω²T)",
                   "within 0.1 %"],
                  [[f"{r['young_gpa']:g}", f"{r['axial_period_s']:.0f}", f"{r['tension_cm_max_n']:.1f}",
                    f"{r['tension_eq29_max_n']:.1f}", f"{100 * r['excess']:.2f} %", f"{100 * r['predicted']:.2f} %",
                    mark(r["excess"] <= 1e-3)] for r in lag["rows"]])
        rep.p("Settled start: the peak tension at the centre of mass exceeds eq (29) on the same states by the "
              "spring's quasi-static "
              "lag −T̈/(ω²T) (T̈/T of the rigid flyby's eq-29 tension at its peak, "
              f"{lag['load_curvature_per_s2']:.3g} s⁻², a {lag['load_time_scale_s']:.0f}-s time scale; ω the axial "
              "mode's), proportional to 1/E: 0.1 % of eq (29) holds only above about 1000 GPa "
              "(docs/beyond_the_paper.md).")
        res["axial_lag"] = lag
        rep.fig(axial_lag_figure(lag, Path(work) / "elastic"), "Elastic tether — the settled start's excess over "
                "eq (29) is the axial lag, ∝ 1/E", "elastic_axial_lag.png")
    return res


def axial_lag_rows(planet: str = "venus", theta0_deg: float = 95.0, rate_deg_s: float = 0.16,
                   youngs_gpa=(50.0, 100.0, 150.0, 400.0, 1000.0), damping_ratio: float = 1e-3,
                   dt_s: float = 20.0) -> dict:
    """Why the settled elastic tether's peak tension sits above eq (29): the quasi-static lag.

    A spring of stiffness k = EA/l0 carrying the axial mass M (m* for a tether strained in place)
    under a slowly varying load T(t) follows it with l = l0 (1 + T/EA) plus the inertial correction:
    the tension is T - M l'' = T - M l0 T''/EA = T - T''/w^2, w^2 = k/M. At the load's peak T'' < 0,
    so the tension at the centre of mass (core.elastic.cm_tension: eq 29 plus the axial inertia)
    exceeds eq (29) on the same states (which has no l'' term) by -T''/(w^2 T), relative:
    a quantity of the rigid flyby (T''/T at the peak, here by central differences in time on the
    rigid eq-29 tension) over the axial mode's w^2, proportional to 1/E. Any ringing left from
    the start would show as the difference between this prediction and the measured excess."""
    from ..core import kernels as K, simulate
    from ..core.elastic import Elasticity, simulate_elastic

    ps = data.paper_system()
    fb0 = data.paper_flyby(planet, math.radians(theta0_deg), math.radians(rate_deg_s))
    mt = size_tether(fb0, ps.material).tether_mass
    fb = fb0.with_system(fb0.system.with_tether_mass(mt))
    sol, s = simulate(fb)
    c = fb.conic
    t_peak = c.time_from_periapsis(s.f_at_tension_max)

    def tension(t):
        return sol.quantity(K.Q_TENSION_CM, c.true_anomaly_at(t))

    t0 = tension(t_peak)
    curvature = (tension(t_peak + dt_s) - 2.0 * t0 + tension(t_peak - dt_s)) / dt_s ** 2 / t0   # T''/T, 1/s^2
    rows = []
    for e in youngs_gpa:
        r = simulate_elastic(fb, ps.material, Elasticity(e * 1e9, damping_ratio=damping_ratio), tether_mass=mt)
        _, _, k, _, m_axial = K.elastic_spring(r.solution.p)
        w2 = k / m_axial
        rows.append({"young_gpa": e, "axial_period_s": 2.0 * math.pi / math.sqrt(w2),
                     "tension_cm_max_n": r.tension_cm_max, "spring_tension_max_n": r.spring_tension_max,
                     "tension_eq29_max_n": r.tension_max,
                     "excess": r.tension_cm_max / r.tension_max - 1.0, "predicted": -curvature / w2})
    return {"planet": planet, "tether_mass_kg": mt, "rigid_tension_max_n": s.tension_max,
            "load_curvature_per_s2": curvature, "load_time_scale_s": 1.0 / math.sqrt(-curvature),
            "damping_ratio": damping_ratio, "rows": rows}


def axial_lag_figure(res: dict, out_dir) -> str:
    plt = _plt()
    out = ensure_writable_dir(Path(out_dir), "out")
    e = np.array([r["young_gpa"] for r in res["rows"]])
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    ax.loglog(e, [100 * r["excess"] for r in res["rows"]], "o",
              label="elastic dumbbell: peak T at the centre / peak eq (29) − 1")
    ee = np.geomspace(e.min(), e.max(), 50)
    scale = res["rows"][0]["predicted"] * res["rows"][0]["young_gpa"]
    ax.loglog(ee, 100 * scale / ee, "-", lw=1.0, label="quasi-static lag −T''/(ω² T) (rigid flyby's T'', axial ω)")
    ax.axhline(0.1, color="r", ls="--", lw=0.8, label="0.1 % of eq (29)")
    ax.set_xlabel("Young's modulus E [GPa]")
    ax.set_ylabel("excess over eq (29) [%]")
    ax.set_title(f"{res['planet'].capitalize()} Table 3 tether, settled start: the excess is the axial lag, ∝ 1/E",
                 fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = save_figure(fig, out / "elastic_axial_lag.png")
    plt.close(fig)
    return str(path)


def mark(ok: bool) -> str:
    return "✔" if ok else "✘"
