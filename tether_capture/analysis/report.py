"""The paper reproduction report: every table and figure the project can produce, beside the paper.

``write_report(out_dir, quick)`` runs the reproductions and writes ``report.md`` and
``report.html`` (figures as PNG under ``figures/``). Every check mark is computed
from the numbers, never typed.
"""
from __future__ import annotations

import html
import math
import platform
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import __version__, data
from ..core import libration as LIB
from ..core.capture import BOUND_ECCENTRICITY, DESIGN_MARGIN_ECCENTRICITY
from ..outputs import ensure_writable_dir, save_figure
from . import control as C
from . import maps, search as S

OK, NO = "✔", "✘"

TABLE2 = {"venus": (1.148, 0.362, 104.7), "earth": (1.152, 0.402, 117.1), "mars": (1.640, 0.697, 213.9),
          "jupiter": (1.018, 0.268, 76.2), "saturn": (1.048, 0.418, 122.2), "uranus": (1.103, 0.521, 155.0),
          "neptune": (1.062, 0.355, 102.4)}
TABLE3 = {"venus": (95, 0.16, 0.6979, 37.1, 64.6), "earth": (340, 0.19, 0.7780, 46.1, 60.6),
          "mars": (25, 0.40, 1.410, 151.5, 29.2), "jupiter": (150, 0.19, 0.6594, 33.1, 56.6),
          "saturn": (25, 0.28, 0.9394, 67.2, 45.0), "uranus": (225, 0.33, 1.1195, 95.5, 38.4),
          "neptune": (190, 0.21, 0.7331, 40.9, 60.1)}
TIE_REL = 1e-4                # Saturn 25°/205° and Uranus 225°/45° are symmetric ties to about 1e-5
NEAR_TIES = {"mars": 2e-3}    # Mars at 0.40 deg/s is nearly flat in θ0 (5° vs the paper's 25°)
FIG12A_WINDOW = (50.0, 108.0)  # deg, "50 deg < θ0 < 108 deg"
FIG13_POINT = (95.0, 13.0, 0.18)   # θ0, φ0 (deg) and the inclination change (deg) the paper gives
TUMBLING_E = 0.31             # "the librations become chaotic at orbit eccentricities of about 0.31"

# The readings, with Table 1 and the capture rule filled in from config/ and core/capture.py
READINGS = """\
- Arrival (Table 2): eqs (35)-(37) with Isp = {isp:g} s, g = {g:g} m/s², m2 = {m2:g} kg. Eq (36) is the Δv to a
  parabolic orbit (e = 1), while the tether case asks e2 < {margin:g}: the paper's modelling choice.
- Flyby from f0 = 30° − acos(−1/e) to −f0; the tabulated θ̇0 is the libration rate relative to the local
  vertical (θ'0 = θ̇0 / ḟ(f0)).
- m1 at x = −r1, m2 at x = +r2 with r1 = L(m2 + mt/2)/m, r2 = L(m1 + mt/2)/m.
- Sizing: A ← F·Tmax(A)/σ from A = 0 until the relative change is below 1e-7; the tether mass updates
  r1, r2, m*, Φ1-Φ4 every iteration; Tmax is eq (29)'s maximum over the whole flyby on the continuous
  (dense-output) solution: every integrator step is sampled and every sub-interval whose curvature bound
  can beat the best is refined (a peak inside a step is never missed). Capture for the sizing: the design
  margin min e2 < {margin:g}, released at that minimum; where the paper speaks of capture without a margin
  (Fig. 12a, Figs. 14-15) it means a bound orbit, e2 < 1.
- Eq (6) lacks Φ4·l in its gravity-gradient term (eq 15 is used); the inclination comes from h = R × V
  (eq 21 gives the periapsis latitude); with a varying length the end-mass velocity includes ẋ.
- Controlled capture: u = T / [m1(m2 + mt)ḟ²L/m], eq (43) with u0 the zero-length-acceleration input,
  λc linear between n nodes over f0 … −f0; J = max |l̇| up to the release point, with min e2 ≤ {margin:g} and
  T > 0 as constraints. The paper's reel rates (100 and 135 m/s) are an upper bound to beat.
- Integration: compiled DOP853 at rtol = atol = 1e-9 (the paper: a variable-order method at 1e-9)."""

REPORT_TIME_LIMIT_S = 1e6   # the report's optimisations stop on their evaluation budget only


class Report:
    def __init__(self, out: Path):
        self.out = out
        self.fig_dir = ensure_writable_dir(out / "figures", "out")
        self.blocks = []   # ("h", text) | ("p", text) | ("table", header, rows) | ("img", path, caption)

    def h(self, text):
        self.blocks.append(("h", text))

    def p(self, text):
        self.blocks.append(("p", text))

    def table(self, header, rows):
        self.blocks.append(("table", header, rows))

    def fig(self, src, caption, name=None):
        src = Path(src)
        dst = self.fig_dir / (name or src.name)
        if src.resolve() != dst.resolve():
            shutil.copyfile(src, dst)
        self.blocks.append(("img", f"figures/{dst.name}", caption))

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append(f"\n## {b[1]}\n")
            elif b[0] == "p":
                out.append(b[1] + "\n")
            elif b[0] == "table":
                out.append("| " + " | ".join(b[1]) + " |")
                out.append("|" + "---|" * len(b[1]))
                for r in b[2]:
                    out.append("| " + " | ".join(str(c) for c in r) + " |")
                out.append("")
            else:
                out.append(f"![{b[2]}]({b[1]})\n\n*{b[2]}*\n")
        return "\n".join(out)

    def html(self, title) -> str:
        parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
                 "<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto;line-height:1.4}"
                 "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #aaa;padding:3px 8px;"
                 "text-align:right}th{background:#eee}img{max-width:100%}</style></head><body>",
                 f"<h1>{html.escape(title)}</h1>"]
        for b in self.blocks:
            if b[0] == "h":
                parts.append(f"<h2>{html.escape(b[1])}</h2>")
            elif b[0] == "p":
                parts.append("<p>" + html.escape(b[1]).replace("\n", "<br>") + "</p>")
            elif b[0] == "table":
                parts.append("<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in b[1]) + "</tr>")
                for r in b[2]:
                    parts.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>")
                parts.append("</table>")
            else:
                parts.append(f"<figure><img src='{b[1]}' alt='{html.escape(b[2])}'>"
                             f"<figcaption>{html.escape(b[2])}</figcaption></figure>")
        parts.append("</body></html>")
        return "\n".join(parts)


def mark(ok: bool) -> str:
    return OK if ok else NO


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _fig4(rep: Report):
    """Fig. 4a: in-plane libration in hyperbolic orbits from theta = theta' = 0, with the turning points
    (core/libration.py); Fig. 4b: snapshots."""
    plt = _plt()
    venus = data.arrival("venus")
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    spins, turns = {}, {}
    for n, e in enumerate((1.1, 1.5, 2.0)):
        sol = LIB.libration(e, *LIB.FIG4_SPAN, venus.mu, venus.periapsis_radius)
        fs = np.linspace(*LIB.FIG4_SPAN, 801)
        th = sol.sample(fs)[:, 0]
        ax.plot(np.degrees(fs), np.degrees(th), color=f"C{n}", label=f"e = {e}")
        tp = LIB.turning_point(e, venus.mu, venus.periapsis_radius)
        turns[e] = tp
        ax.plot(math.degrees(tp.true_anomaly), math.degrees(tp.theta), "v", color=f"C{n}", ms=7,
                label=f"turning point f = {math.degrees(tp.true_anomaly):.1f}°")
        spins[e] = tp.final_rate
    ax.axvline(0.0, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("true anomaly [deg]")
    ax.set_ylabel("in-plane libration θ [deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    ax.set_title("In-plane libration in hyperbolic orbits, θ0 = θ'0 = 0 (Fig. 4a)")
    fig.tight_layout()
    p = save_figure(fig, rep.fig_dir / "fig4a.png")
    plt.close(fig)
    # Fig. 4b: snapshots of the tether along the e = 1.5 orbit, tether enlarged
    sol = LIB.libration(1.5, *LIB.FIG4_SPAN, venus.mu, venus.periapsis_radius)
    conic = sol.flyby.conic
    system = sol.flyby.system
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    fs = np.linspace(-2.0, 2.0, 400)
    R = np.array([conic.radius(f) for f in fs])
    ax.plot(R * np.cos(fs) / 1e3, R * np.sin(fs) / 1e3, color="0.6", lw=0.8, label="centre of mass")
    ax.add_patch(plt.Circle((0, 0), 0.9 * venus.periapsis_radius / 1e3, color="0.85", zorder=0))
    r1, r2 = system.distances()
    scale = 0.08 * float(np.max(R)) / system.length
    inertial = {}
    for f in np.linspace(-2.0, 2.0, 25):
        th = sol.state_at(f)[0]
        a = f + th
        inertial[round(float(f), 6)] = a
        x, y = conic.radius(f) * math.cos(f), conic.radius(f) * math.sin(f)
        ax.plot([(x - scale * r1 * math.cos(a)) / 1e3, (x + scale * r2 * math.cos(a)) / 1e3],
                [(y - scale * r1 * math.sin(a)) / 1e3, (y + scale * r2 * math.sin(a)) / 1e3], "k-", lw=1.2)
        ax.plot((x + scale * r2 * math.cos(a)) / 1e3, (y + scale * r2 * math.sin(a)) / 1e3, "o", color="C0", ms=3)
    ax.plot([], [], "o", color="C0", ms=3, label="payload end")
    ax.set_aspect("equal")
    ax.set_xlabel("x [km]")
    ax.set_ylabel("y [km]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left")
    ax.set_title("Tether orientation, e = 1.5, θ0 = θ'0 = 0 (tether enlarged; Fig. 4b)")
    fig.tight_layout()
    p_b = save_figure(fig, rep.fig_dir / "fig4b.png")
    plt.close(fig)
    keys = sorted(inertial)
    before = abs(inertial[0.0] - inertial[keys[0]])
    after = abs(inertial[keys[-1]] - inertial[0.0])
    return p, spins, p_b, before, after, turns


def _tumbling(rep: Report):
    """Ref. 24 via the paper: from the local vertical at rest at periapsis an elliptic orbit's libration
    turns into tumbling (|θ| > 90° within 40 orbits) above e of about 0.31."""
    plt = _plt()
    venus = data.arrival("venus")
    threshold, scan = LIB.tumbling_threshold(venus.mu, venus.periapsis_radius)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 7.5))
    shown = [round(threshold - 0.01, 2), round(threshold + 0.01, 2)] if threshold else [0.30, 0.32]
    for n, e in enumerate(shown):
        sol = LIB.libration(e, 0.0, 2 * math.pi * LIB.TUMBLE_ORBITS, venus.mu, venus.periapsis_radius)
        t = LIB.tumbling(e, venus.mu, venus.periapsis_radius)
        end = sol.f_end if t.onset_true_anomaly is None else min(sol.f_end, t.onset_true_anomaly + 4 * math.pi)
        fs = np.linspace(0.0, end, 20001)
        a1.plot(fs / (2 * math.pi), np.degrees(sol.sample(fs)[:, 0]), color=f"C{n}",
                label=f"e = {e:.2f}: " + (f"tumbles after {t.onset_orbits:.1f} orbits" if t.tumbles
                                          else f"librates, max |θ| = {math.degrees(t.max_abs_theta):.0f}°"))
    for y in (90, -90):
        a1.axhline(y, color="k", lw=0.8, ls="--")
    a1.set_ylim(-200, 200)
    a1.set_xlabel("orbits from periapsis")
    a1.set_ylabel("in-plane libration θ [deg]")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a1.set_title("From the local vertical at rest at periapsis, elliptic orbits")
    es = [t.eccentricity for t in scan]
    a2.plot([t.eccentricity for t in scan if t.tumbles], [t.onset_orbits for t in scan if t.tumbles], "o-",
            color="C3", label="orbits until |θ| > 90°")
    a2.plot([t.eccentricity for t in scan if not t.tumbles], [LIB.TUMBLE_ORBITS] * sum(not t.tumbles for t in scan),
            "x", color="C0", label=f"librates for {LIB.TUMBLE_ORBITS} orbits")
    if threshold:
        a2.axvline(threshold, color="k", lw=0.8, ls="--", label=f"threshold e = {threshold:.3f}")
    a2.axvline(TUMBLING_E, color="0.5", lw=0.8, ls=":", label=f"paper: about {TUMBLING_E}")
    a2.set_xlim(min(es), max(es))
    a2.set_xlabel("orbit eccentricity e")
    a2.set_ylabel("orbits until tumbling")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    fig.tight_layout()
    path = save_figure(fig, rep.fig_dir / "tumbling.png")
    plt.close(fig)
    return path, threshold, scan


def write_report(out_dir, quick: bool = False, progress=print) -> dict:
    t_start = time.perf_counter()
    out = ensure_writable_dir(Path(out_dir), "out")
    rep = Report(out)
    work = Path(tempfile.mkdtemp(prefix="tether_capture_report_"))
    verdicts = {}
    ps = data.paper_system()

    rep.p(f"tether_capture {__version__}, Python {platform.python_version()}, "
          f"{'quick' if quick else 'full'} run. Paper: *Tethered Planetary Capture Maneuvers*.")
    rep.h("Readings of the paper used here")
    rep.p(READINGS.format(isp=ps.specific_impulse, g=ps.standard_gravity, m2=ps.payload_mass,
                          margin=DESIGN_MARGIN_ECCENTRICITY))

    # --- Table 2 -------------------------------------------------------------------
    progress("Table 2")
    rows = []
    ok2 = True
    for planet, (e, dv, mp) in TABLE2.items():
        arr = data.arrival(planet)
        m = arr.propellant_mass(ps.payload_mass, ps.specific_impulse, ps.standard_gravity)
        ours = (f"{arr.eccentricity:.3f}", f"{arr.capture_delta_v / 1e3:.3f}", f"{m:.1f}")
        good = ours == (f"{e:.3f}", f"{dv:.3f}", f"{mp:.1f}")
        ok2 &= good
        rows.append([planet, f"{e:.3f}", ours[0], f"{dv:.3f}", ours[1], f"{mp:.1f}", ours[2], mark(good)])
    rep.h("Table 2: arrival conditions and chemical propellant")
    rep.table(["planet", "e paper", "e ours", "Δv km/s paper", "Δv ours", "m_prop kg paper", "m_prop ours",
               "every digit"], rows)
    verdicts["table2"] = ok2

    # --- Table 3 (search) ---------------------------------------------------------------
    progress("Table 3 (exhaustive search, 20,664 sizings)")
    grid = S.make_grid("all")
    tables = S.run_search(grid, work / "search")
    summ = {r["planet"]: r for r in S.summary(grid, tables)}
    rows = []
    ok3 = True
    for planet, (th, rate, d, mt, sav) in TABLE3.items():
        r = summ[planet]
        j = int(np.argmin(abs(grid.rates_deg_s - rate)))
        i = int(np.argmin(abs(grid.thetas_deg - th)))
        at_paper = float(tables[planet]["tether_mass_kg"][j, i]) if S.feasible(
            tables[planet], planet=planet, length_m=grid.length_m)[j, i] else math.inf
        rel = at_paper / r["tether_mass_kg"] - 1.0
        # the symmetric partner 180° away at the optimum's rate (Saturn 25/205, Uranus 225/45)
        jo = int(np.argmin(abs(grid.rates_deg_s - r["rate0_deg_s"])))
        io = int(np.argmin(abs(grid.thetas_deg - (r["theta0_deg"] + 180.0) % 360.0)))
        partner = float(tables[planet]["tether_mass_kg"][jo, io]) / r["tether_mass_kg"] - 1.0
        if r["theta0_deg"] == th:
            theta_txt, theta_ok = f"{r['theta0_deg']:.0f}", True
        elif rel <= TIE_REL:
            theta_txt, theta_ok = f"{r['theta0_deg']:.0f} (tie {rel:.1e})", True
        elif planet in NEAR_TIES and rel <= NEAR_TIES[planet]:
            theta_txt, theta_ok = f"{r['theta0_deg']:.0f} (near-tie {100 * rel:.3f} %)", True
        else:
            theta_txt, theta_ok = f"{r['theta0_deg']:.0f} (paper's θ0 {100 * rel:+.3f} %)", False
        dm = 100 * (r["tether_mass_kg"] / mt - 1)
        dd = 100 * (r["diameter_mm"] / d - 1)
        good = abs(dm) <= 0.5 and abs(dd) <= 0.2 and abs(r["rate0_deg_s"] - rate) < 1e-9 and theta_ok
        ok3 &= good
        rows.append([planet, th, theta_txt, f"{(r['theta0_deg'] + 180) % 360:.0f}: {partner:+.1e}",
                     f"{rate:.2f}", f"{r['rate0_deg_s']:.2f}", f"{d}", f"{r['diameter_mm']:.4f}", f"{dd:+.2f} %",
                     f"{mt}", f"{r['tether_mass_kg']:.2f}", f"{dm:+.2f} %", f"{sav}", f"{r['mass_saving_pct']:.1f}",
                     mark(good)])
    rep.h("Table 3: optimum tether masses, 100-km tether (search at 5° and 0.01 deg/s)")
    rep.table(["planet", "θ0 paper", "θ0 ours", "θ0 + 180°: mass vs ours", "θ̇0 paper", "θ̇0 ours", "d mm paper",
               "d ours", "Δd", "mt kg paper", "mt ours", "Δmt", "saving % paper", "saving ours",
               "mass ±0.5 %, d ±0.2 %, θ0"], rows)
    rep.p(f"θ0 is the paper's, or a tie: the paper's θ0 (at the paper's rate) within {TIE_REL:g} of our optimum's "
          "mass (the symmetric optima θ0 and θ0 + 180°, whose masses the fourth column compares); Mars alone is a "
          f"documented near-tie (nearly flat in θ0 at 0.40 deg/s), accepted within {100 * NEAR_TIES['mars']:g} %. "
          "Any other θ0 counts as a mismatch. Tmax and min e2 are global over the dense output (every step "
          "examined): the step-point search this replaced made Saturn 330° and Uranus 100° look lighter.")
    verdicts["table3"] = ok3
    progress("Beyond the paper: stability against the Sun")
    rep.h("Beyond the paper: stability against the Sun (Table 3 beside a stable capture)")
    from . import beyond
    beyond.hill_section(rep, grid, tables, work, quick)
    rep.h("Beyond the paper: an elastic tether (margin against E, snap-start overshoot)")
    beyond.elastic_section(rep, quick, work)
    fig5 = maps.propellant_chart(list(summ.values()), work / "fig5")
    rep.fig(fig5["figure"], "Fig. 5 — tether mass well below the propellant at every planet: "
            f"{mark(all(r['tether_mass_kg'] < r['m_prop_kg'] for r in summ.values()))}", "fig5.png")

    # --- Fig. 4 -----------------------------------------------------------------------
    progress("Fig. 4")
    p4, spins, p4b, before, after, turns = _fig4(rep)
    tf = {e: math.degrees(t.true_anomaly) for e, t in turns.items()}
    toward = 0.0 <= tf[1.1] < tf[1.5] < tf[2.0]
    rep.fig(p4, "Fig. 4a — the tether swings negatively before periapsis and starts spinning after it, "
            f"faster for larger e: {mark(spins[2.0] > spins[1.5] > spins[1.1] > 0)}; the turning point (least θ) "
            "lies at or after periapsis and moves toward it as e → 1: f = "
            + ", ".join(f"{tf[e]:.1f}° (e = {e})" for e in (2.0, 1.5, 1.1)) + f" {mark(toward)}", "fig4a.png")
    verdicts["fig4a_turning_point"] = toward
    rep.fig(p4b, "Fig. 4b — the tether barely rotates (in inertial space) on approach and commences rotation "
            f"at periapsis: turned {math.degrees(before):.0f}° before, {math.degrees(after):.0f}° after "
            f"{mark(after > 3 * before)}", "fig4b.png")
    progress("Tumbling threshold (elliptic orbits, 40 orbits)")
    ptum, threshold, scan = _tumbling(rep)
    above = [t for t in scan if threshold is not None and t.eccentricity >= threshold]
    tum_ok = threshold is not None and abs(threshold - TUMBLING_E) <= 0.01 and all(t.tumbles for t in above)
    rep.fig(ptum, "Tumbling — from the local vertical at rest at periapsis, an elliptic orbit's libration turns "
            f"into tumbling (|θ| > 90° within {LIB.TUMBLE_ORBITS} orbits) above e = "
            + (f"{threshold:.3f}" if threshold else "none found")
            + f" (paper: about {TUMBLING_E}); every scanned e above it tumbles: {mark(tum_ok)}", "tumbling.png")
    verdicts["tumbling_threshold"] = tum_ok

    # --- Figs. 6-8 ------------------------------------------------------------------------
    progress("Figs. 6-8 (length sweep)")
    lengths = [100.0, 135.0] if quick else [100.0 + 5 * k for k in range(9)]
    planets = ["venus"] if quick else "all"
    sw = maps.sweep_length(planets, lengths, work / "sweep")
    v135 = [r for r in sw["rows"] if r["planet"] == "venus" and abs(r["length_km"] - 135) < 1e-9][0]
    by = {}
    for r in sw["rows"]:
        by.setdefault(r["planet"], []).append(r["tether_mass_kg"])
    flat = all(max(v) / min(v) < 1.1 for v in by.values())
    rep.fig(sw["figure"], f"Figs. 6-8 — tether mass rather insensitive to length: {mark(flat)} "
            f"(largest ratio {max(max(v) / min(v) for v in by.values()):.3f}); Venus' optimal rate about "
            f"0.08 deg/s at 135 km: {v135['rate0_deg_s']:.2f} deg/s {mark(abs(v135['rate0_deg_s'] - 0.08) <= 0.01)}",
            "fig6_8.png")

    # --- Fig. 9 ------------------------------------------------------------------------
    progress("Fig. 9")
    cm = maps.contour_map("venus", 100.0, work / "fig9")
    rep.fig(cm["figure"], "Fig. 9 — Venus mass contours; the global minimum at "
            f"({cm['theta0_deg']:.0f}°, {cm['rate0_deg_s']:.2f} deg/s), {cm['tether_mass_kg']:.1f} kg: "
            f"{mark(cm['theta0_deg'] == 95 and abs(cm['rate0_deg_s'] - 0.16) < 1e-9)}", "fig9.png")

    # --- Figs. 10-11 (through the node suite) ---------------------------------------------
    progress("Figs. 10-11 (node suite, recorded)")
    from ..analysis.bag_figures import plot_bag
    from ..bag import read_bag, scenario_yaml_text
    from ..ros.bringup import run_suite
    from ..ros.nodes.recorder import RecorderNode
    from ..scenario import load_scenario

    scen = load_scenario(data.config_dir() / "scenarios" / "table3_venus.yaml")
    bag = work / "venus_bag"
    res = run_suite(scen, extra_nodes=[lambda ctx: RecorderNode(bag, scenario_yaml=scenario_yaml_text(scen),
                                                                context=ctx)])
    figs = plot_bag(bag, work / "venus_plots")
    contents = read_bag(bag)
    tmax = max(m.tension_cm for m in contents.states if not m.released)
    f_rel = math.degrees(res.release.true_anomaly)
    rep.fig(figs[0], f"Fig. 10a — release near periapsis (f = {f_rel:.2f}°): {mark(abs(f_rel) < 10)}; the end "
            "masses' eccentricities move in opposite directions", "fig10a.png")
    rep.fig(figs[1], f"Fig. 10b — peak tension just over 1000 N ({tmax:.0f} N): {mark(1000 < tmax < 1100)}",
            "fig10b.png")
    rep.fig(figs[4], "Fig. 11 — tether orientation: along the local vertical at the release", "fig11.png")

    # --- Fig. 12 ------------------------------------------------------------------------
    progress("Fig. 12")
    sens = maps.sensitivity("venus", 95.0, 0.16, 37.1, work / "fig12", theta_step_deg=2.0 if quick else 0.5,
                            rate_step_deg_s=0.002 if quick else 0.001)
    win = sens["bound_windows_deg"]
    margin = sens["design_margin_windows_deg"]
    win_txt = ", ".join(f"{a:.1f}° .. {b:.1f}°" for a, b in win) or "none"
    margin_txt = ", ".join(f"{a:.1f}° .. {b:.1f}°" for a, b in margin) or "none"
    win_ok = len(win) == 1 and abs(win[0][0] - FIG12A_WINDOW[0]) <= 1 and abs(win[0][1] - FIG12A_WINDOW[1]) <= 1
    rep.fig(sens["figures"][0], f"Fig. 12a — capture window (a bound orbit, e2 < {BOUND_ECCENTRICITY:g}) at 0.16 "
            f"deg/s: paper {FIG12A_WINDOW[0]:g}° < θ0 < {FIG12A_WINDOW[1]:g}°, ours {win_txt} (within 1°: "
            f"{mark(win_ok)}); with the design margin e2 < {DESIGN_MARGIN_ECCENTRICITY}: {margin_txt}. Edges "
            "bisected to 0.01°.", "fig12a.png")
    near = [m for m in sens["rate_local_minima_deg_s"] if abs(m - 0.225) < 0.006]
    rep.fig(sens["figures"][1], "Fig. 12b — local minimum near 0.225 deg/s: "
            f"{mark(bool(near))} ({near[0] if near else 'none'}); an error of 0.01 deg/s changes e2 by up to "
            f"{sens['max_e2_change_per_0.01_deg_s']:.3f} (paper 0.08)", "fig12b.png")
    verdicts["fig12a_window"] = win_ok

    # --- Figs. 13-14 ---------------------------------------------------------------------
    progress("Figs. 13-14")
    inc = maps.inclination_map("venus", 0.16, 37.1, work / "fig13", theta_step_deg=10.0 if quick else 5.0,
                               phi_step_deg=2.0 if quick else 1.0)
    pt = inc["paper_point"]
    i_h, i_21 = pt["inclination_h_deg"], pt["inclination_eq21_deg"]
    paper_i = FIG13_POINT[2]
    eq21_matches = abs(i_21 - paper_i) < abs(i_h - paper_i) and abs(i_21 - paper_i) <= 0.02
    rep.fig(inc["figures"][0], "Fig. 13 — only slight inclination changes at capture (largest "
            f"{inc['max_inclination_deg_where_captured']:.2f}°): {mark(inc['max_inclination_deg_where_captured'] < 1)}."
            f" At (θ0, φ0) = ({pt['theta0_deg']:g}°, {pt['phi0_deg']:g}°) the paper gives {paper_i}°: the "
            f"inclination from h = R × V is {i_h:.3f}°, eq (21) (the periapsis latitude) gives {i_21:.3f}°; "
            + ("the paper's value is eq (21)'s reading " if eq21_matches else "neither reading matches ")
            + mark(eq21_matches), "fig13.png")
    verdicts["fig13_point"] = eq21_matches
    rep.fig(inc["figures"][1], "Fig. 14 — inclination changes of about 1° away from periapsis "
            f"({inc['history_max_payload_inclination_deg']:.2f}°): "
            f"{mark(0.5 < inc['history_max_payload_inclination_deg'] < 2)}", "fig14.png")

    # --- Table 4, Figs. 15-18 ---------------------------------------------------------------
    rows = []
    for name, paper_j, limit in (("table4_case1", 100.0, 1.5), ("table4_case2", 135.0, 20.0)):
        progress(f"Table 4 {name}")
        # the seeded evaluation budget decides the result, not the machine's speed
        case = C.load_case(data.config_dir() / "control" / f"{name}.yaml")
        case = C.case_from_dict(dict(case.values, time_limit_s=REPORT_TIME_LIMIT_S), case.source)
        if quick:
            case = C.case_from_dict(dict(case.values, optimizer="polish",
                                         max_evaluations=1500 if name.endswith("1") else 6000), case.source)
        r = C.optimize(case)
        ev = r.best
        figs = C.control_figures(case, ev, work / name, name)
        sized = C.sized_mass(case, ev)
        unc = C.evaluate(case, [1.0] * case["nodes"])
        good = ev.captured and ev.max_reel_rate <= limit
        verdicts[name] = good
        rows.append([name, f"{unc.e2_at_release:.4f}", f"{paper_j:g}", f"{ev.max_reel_rate:.2f}",
                     f"{ev.e2_at_release:.5f}", f"{math.degrees(ev.release_true_anomaly):.1f}",
                     f"{ev.length_max / 1e3:.1f}", f"{sized['tether_mass_kg']:.1f}",
                     f"{sized['line_density_mass_kg']:.1f}", f"{r.wall_s:.0f}", mark(good)])
        label = "15-16" if name.endswith("1") else "17-18"
        rep.fig(figs[0], f"Figs. {label.split('-')[0]} — {name}: payload eccentricity and control tension, with "
                "and without control", f"{name}_a.png")
        rep.fig(figs[1], f"Figs. {label.split('-')[1]} — {name}: length and reel rate", f"{name}_b.png")
    if not quick:
        progress("Table 4 case 2 with the length capped at 157.7 km")
        case = C.load_case(data.config_dir() / "control" / "table4_case2.yaml")
        case = C.case_from_dict(dict(case.values, length_cap_m=157700.0, time_limit_s=REPORT_TIME_LIMIT_S),
                                case.source)
        r = C.optimize(case)
        ev = r.best
        sized = C.sized_mass(case, ev)
        unc = C.evaluate(case, [1.0] * case["nodes"])
        rows.append(["case 2, l ≤ 157.7 km", f"{unc.e2_at_release:.4f}", "135", f"{ev.max_reel_rate:.2f}",
                     f"{ev.e2_at_release:.5f}", f"{math.degrees(ev.release_true_anomaly):.1f}",
                     f"{ev.length_max / 1e3:.1f}", f"{sized['tether_mass_kg']:.1f}",
                     f"{sized['line_density_mass_kg']:.1f}", f"{r.wall_s:.0f}", mark(ev.captured and ev.max_reel_rate < 135)])
    rep.h("Table 4: controlled capture")
    rep.table(["case", "min e2 without control", "J paper m/s", "J ours m/s", "e2 at release", "release f deg",
               "max length km", "sized mt kg (eq 30-31)", "0.371 kg/km × l_max", "wall s",
               "captured, J ≤ 1.5 / 20 m/s"], rows)
    rep.p("The paper's case 2 tether, 58.5 kg (56 % of the 104.7 kg of propellant), is 0.371 kg/km times its "
          "157.7-km maximum length; the capped row holds the length to that.")

    rep.h("Dispersions: capture probability and robust tether mass at the Venus optimum (Monte Carlo)")
    from . import montecarlo
    montecarlo.report_section(rep, work / "montecarlo", quick, progress)

    wall = time.perf_counter() - t_start
    rep.h("Summary")
    rep.table(["item", "meets the fidelity bar"], [[k, mark(v)] for k, v in verdicts.items()])
    rep.p(f"Run time {wall:.0f} s.")
    md = out / "report.md"
    md.write_text("# tether_capture: paper reproduction report\n\n" + rep.markdown())
    (out / "report.html").write_text(rep.html("tether_capture: paper reproduction report"))
    shutil.rmtree(work, ignore_errors=True)
    return {"report_md": str(md), "report_html": str(out / "report.html"), "verdicts": verdicts, "wall_s": wall,
            "figures": sorted(str(p) for p in rep.fig_dir.glob("*.png"))}
