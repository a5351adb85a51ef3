"""Length sweep (Figs. 6-8), mass contours (Fig. 9), sensitivity (Fig. 12),
out-of-plane effects (Figs. 13-14) and tether against propellant (Fig. 5).

Each function writes its data (CSV/NPZ) and a PNG into ``out_dir`` and returns a
dict that says what it found and where the files are.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import data
from ..core import BODY_MAIN, BODY_PAYLOAD, errors, schema, solve, summarize
from ..core import kernels as K
from ..outputs import ensure_writable_dir, save_figure, write_json, write_table
from . import search as S
from ..core.capture import BOUND_ECCENTRICITY, DESIGN_MARGIN_ECCENTRICITY


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _flyby(planet, theta0_deg, rate_deg_s, length_m=None, tether_mass=0.0, phi0_deg=0.0, phi_rate_deg_s=0.0):
    return data.paper_flyby(planet, *map(math.radians, (theta0_deg, rate_deg_s, phi0_deg, phi_rate_deg_s)),
                            length=length_m, tether_mass=tether_mass)


# --- Figs. 6-8 -------------------------------------------------------------------
def sweep_length(planets, lengths_km, out_dir, *, grid_kw=None, scheduler=None, workers=None, progress=None,
                 interrupt=None) -> dict:
    out = ensure_writable_dir(Path(out_dir), "out")
    rows = []
    for L in lengths_km:
        grid = S.make_grid(planets, L, **(grid_kw or {}))
        tables = S.run_search(grid, out / f"L{L:g}km", scheduler=scheduler, workers=workers,
                              progress=progress, interrupt=interrupt)
        rows.extend(S.summary(grid, tables))
    names = sorted({r["planet"] for r in rows}, key=data.planet_names().index)
    cols = {"planet_index": [], "length_km": [], "theta0_deg": [], "rate0_deg_s": [], "tether_mass_kg": [],
            "diameter_mm": []}
    for r in rows:
        if r["tether_mass_kg"] is None:
            continue
        cols["planet_index"].append(data.planet_names().index(r["planet"]))
        for k in ("length_km", "theta0_deg", "rate0_deg_s", "tether_mass_kg", "diameter_mm"):
            cols[k].append(r[k])
    csv = write_table(out / "length_sweep.csv", cols)
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 10), sharex=True)
    for name in names:
        rr = [r for r in rows if r["planet"] == name and r["tether_mass_kg"] is not None]
        x = [r["length_km"] for r in rr]
        axes[0].plot(x, [r["tether_mass_kg"] for r in rr], "o-", label=name)
        axes[1].plot(x, [r["theta0_deg"] for r in rr], "o-", label=name)
        axes[2].plot(x, [r["rate0_deg_s"] for r in rr], "o-", label=name)
    axes[0].set_ylabel("optimum tether mass [kg]")
    axes[1].set_ylabel("optimal initial angle θ0 [deg]")
    axes[2].set_ylabel("optimal initial rate dθ/dt0 [deg/s]")
    axes[2].set_xlabel("tether length [km]")
    axes[0].legend(fontsize=8, ncol=2)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Optimum configurations against tether length (Figs. 6, 7, 8)")
    fig.tight_layout()
    png = save_figure(fig, out / "length_sweep.png")
    plt.close(fig)
    result = {"rows": rows, "csv": str(csv), "figure": str(png)}
    write_json(out / "length_sweep.json", result)
    return result


# --- Fig. 9 ------------------------------------------------------------------------
def contour_map(planet, length_km, out_dir, *, grid_kw=None, scheduler=None, workers=None, progress=None,
                interrupt=None) -> dict:
    out = ensure_writable_dir(Path(out_dir), "out")
    grid = S.make_grid(planet, length_km, **(grid_kw or {}))
    tables = S.run_search(grid, out / "search", scheduler=scheduler, workers=workers, progress=progress,
                          interrupt=interrupt)[planet]
    S.write_grid(out, grid, {planet: tables})
    opt = S.optimum(grid, tables, planet=planet)
    feas = S.feasible(tables, planet=planet, length_m=grid.length_m)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    TH, R = np.meshgrid(grid.thetas_deg, grid.rates_deg_s)
    mass = np.where(feas, tables["tether_mass_kg"], np.nan)
    cs = ax.contourf(TH, R, mass, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="tether mass where capture is possible [kg]")
    ax.contour(TH, R, tables["e2_min"], levels=[DESIGN_MARGIN_ECCENTRICITY], colors="r", linewidths=1.0)
    ax.plot([], [], "r-", label=f"capture boundary (min e2 = {DESIGN_MARGIN_ECCENTRICITY})")
    if opt is not None:
        j, i = opt
        ax.plot(grid.thetas_deg[i], grid.rates_deg_s[j], "w*", ms=14, mec="k",
                label=f"global minimum {tables['tether_mass_kg'][j, i]:.1f} kg")
    ax.set_xlabel("initial angle θ0 [deg]")
    ax.set_ylabel("initial rate dθ/dt0 [deg/s]")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(f"{planet.capitalize()}: tether mass contours, {length_km:g}-km tether (Fig. 9)"
                 + (", exact gravity" if grid.gravity == "exact" else ""))
    fig.tight_layout()
    png = save_figure(fig, out / "mass_contours.png")
    plt.close(fig)
    res = {"planet": planet, "figure": str(png), "grid_file": str(out / "grid.npz"),
           "feasible_points": int(feas.sum())}
    if opt is not None:
        j, i = opt
        res.update({"theta0_deg": float(grid.thetas_deg[i]), "rate0_deg_s": float(grid.rates_deg_s[j]),
                    "tether_mass_kg": float(tables["tether_mass_kg"][j, i])})
    write_json(out / "mass_contours.json", res)
    return res


# --- Fig. 12 -----------------------------------------------------------------------
def min_eccentricity(planet, theta0_deg, rate_deg_s, tether_mass, length_m=None, gravity="second-order") -> float:
    fb = _flyby(planet, theta0_deg, rate_deg_s, length_m, tether_mass)
    if gravity == "exact":   # exact point-mass gravity, centre of mass free
        from ..core.exact_gravity import simulate_exact
        return simulate_exact(fb, "exact").e2_min
    return summarize(solve(fb)).e2_min


def capture_window(thetas, e2, threshold=DESIGN_MARGIN_ECCENTRICITY):
    """The contiguous intervals of theta where e2 < threshold: [(first, last), ...]."""
    out, start, prev = [], None, None
    for t, e in zip(thetas, e2):
        if e < threshold and start is None:
            start = t
        if e >= threshold and start is not None:
            out.append((float(start), float(prev)))
            start = None
        prev = t
    if start is not None:
        out.append((float(start), float(prev)))
    return out


def _check_initial(theta0_deg, rate_deg_s, tether_mass):
    """The ranges of a scenario file (docs/scenarios.md), at this entry point too."""
    schema.SCENARIO["theta0_deg"].within(theta0_deg)
    schema.SCENARIO["theta_rate0_deg_s"].within(rate_deg_s, "rate0_deg_s")
    schema.SCENARIO["tether_mass_kg"].within(tether_mass)


def refined_windows(thetas, e2, threshold, e2_of_theta, tol_deg=0.01):
    """capture_window with each edge bisected between its grid points to ``tol_deg``.

    An edge at the end of the grid stays where it is. ``e2_of_theta(theta_deg)`` is the
    min e2 at that initial angle.
    """
    thetas = np.asarray(thetas, float)
    step = float(thetas[1] - thetas[0]) if len(thetas) > 1 else 0.0

    def edge(inside, outside):
        while abs(inside - outside) > tol_deg:
            mid = 0.5 * (inside + outside)
            if e2_of_theta(mid) < threshold:
                inside = mid
            else:
                outside = mid
        return 0.5 * (inside + outside)

    out = []
    for a, b in capture_window(thetas, e2, threshold):
        lo = a if a <= thetas[0] else edge(a, a - step)
        hi = b if b >= thetas[-1] else edge(b, b + step)
        out.append((float(lo), float(hi)))
    return out


def sensitivity(planet, theta0_deg, rate_deg_s, tether_mass, out_dir, *, theta_step_deg=0.5,
                rate_step_deg_s=0.001, rate_max_deg_s=0.40, length_km=None, gravity="second-order") -> dict:
    """Fig. 12: min e2 against theta0 (a) and against the rate (b).

    The windows in theta0 are given for both readings of capture (core/capture.py): a bound
    orbit, e2 < 1 (the paper's Fig. 12a window), and the design margin, e2 < 0.995; their
    edges are bisected to 0.01 deg between the grid points.
    """
    from ..core.exact_gravity import GRAVITY_MODELS, gravity_model

    gravity = GRAVITY_MODELS[gravity_model(gravity)]
    out = ensure_writable_dir(Path(out_dir), "out")
    L = None if length_km is None else errors.positive("length_km", length_km) * 1e3
    _check_initial(theta0_deg, rate_deg_s, tether_mass)
    schema.ARGUMENTS["theta_step_deg"].within(theta_step_deg)
    schema.ARGUMENTS["rate_step_deg_s"].within(rate_step_deg_s)
    schema.ARGUMENTS["contour_rate_max_deg_s"].within(rate_max_deg_s, "rate_max_deg_s")
    errors.cost("theta_step_deg", theta_step_deg, 360.0 / errors.positive("theta_step_deg", theta_step_deg),
                1e5, "samples")
    errors.cost("rate_step_deg_s", rate_step_deg_s, errors.finite("rate_max_deg_s", rate_max_deg_s)
                / errors.positive("rate_step_deg_s", rate_step_deg_s), 1e5, "samples")
    thetas = np.arange(0.0, 360.0, errors.positive("theta_step_deg", theta_step_deg))
    rates = np.arange(0.0, rate_max_deg_s + 1e-12, errors.positive("rate_step_deg_s", rate_step_deg_s))
    e_th = np.array([min_eccentricity(planet, t, rate_deg_s, tether_mass, L, gravity) for t in thetas])
    e_r = np.array([min_eccentricity(planet, theta0_deg, r, tether_mass, L, gravity) for r in rates])
    write_table(out / "e2_vs_theta0.csv", {"theta0_deg": thetas, "e2_min": e_th})
    write_table(out / "e2_vs_rate0.csv", {"rate0_deg_s": rates, "e2_min": e_r})
    minima = [float(rates[i]) for i in range(1, len(rates) - 1) if e_r[i] < e_r[i - 1] and e_r[i] < e_r[i + 1]]

    def e2_of_theta(t):
        return min_eccentricity(planet, t, rate_deg_s, tether_mass, L, gravity)

    bound = refined_windows(thetas, e_th, BOUND_ECCENTRICITY, e2_of_theta)
    margin = refined_windows(thetas, e_th, DESIGN_MARGIN_ECCENTRICITY, e2_of_theta)
    plt = _plt()
    figs = []
    for x, y, xl, name, title in (
            (thetas, e_th, "initial angle θ0 [deg]", "e2_vs_theta0.png",
             f"a) dθ/dt0 = {rate_deg_s:g} deg/s"),
            (rates, e_r, "initial rate dθ/dt0 [deg/s]", "e2_vs_rate0.png", f"b) θ0 = {theta0_deg:g} deg")):
        fig, ax = plt.subplots(figsize=(7.5, 4.2))
        ax.plot(x, y)
        ax.axhline(BOUND_ECCENTRICITY, color="k", lw=0.8, ls="-", label=f"bound orbit, e2 < {BOUND_ECCENTRICITY:g}")
        ax.axhline(DESIGN_MARGIN_ECCENTRICITY, color="r", lw=0.8, ls="--",
                   label=f"design margin, e2 < {DESIGN_MARGIN_ECCENTRICITY}")
        if x is thetas:
            for windows, c, lab in ((bound, "0.5", "e2 < 1"), (margin, "r", "e2 < 0.995")):
                for n, (a, b) in enumerate(windows):
                    ax.axvspan(a, b, color=c, alpha=0.15, lw=0,
                               label=f"window {lab}: {a:.1f}° .. {b:.1f}°" if n < 3 else None)
        ax.set_xlabel(xl)
        ax.set_ylabel("minimum achievable payload eccentricity")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"{planet.capitalize()}: {title}, mt = {tether_mass:.1f} kg (Fig. 12)"
                     + (", exact gravity" if gravity == "exact" else ""))
        fig.tight_layout()
        figs.append(str(save_figure(fig, out / name)))
        plt.close(fig)
    res = {"planet": planet, "gravity": gravity, "bound_windows_deg": bound, "design_margin_windows_deg": margin,
           "capture_windows_deg": margin, "rate_local_minima_deg_s": minima,
           "max_e2_change_per_0.01_deg_s": float(np.max(np.abs(e_r[10:] - e_r[:-10]))) if len(e_r) > 10 else None,
           "figures": figs}
    write_json(out / "sensitivity.json", res)
    return res


# --- Figs. 13-14 ---------------------------------------------------------------------
def release_orbit(planet, theta0_deg, rate_deg_s, phi0_deg, tether_mass, length_m=None,
                  gravity="second-order") -> dict:
    """The payload's orbit at its min-e2 point: inclination from h = R x V and eq (21)'s reading.

    Eq (21), i = atan(e_z / sqrt(e_x^2 + e_y^2)), is the latitude of the periapsis (the
    eccentricity vector's elevation); the inclination proper comes from the angular momentum.
    ``gravity="exact"``: the rigid dumbbell under exact point-mass gravity, centre of mass free
    (core/exact_gravity.py); the reference plane is the same, the conic's at the start.
    """
    fb = _flyby(planet, theta0_deg, rate_deg_s, length_m, tether_mass, phi0_deg)
    if gravity == "exact":   # exact point-mass gravity, centre of mass free
        from ..core.exact_gravity import simulate_exact
        r = simulate_exact(fb, "exact")
        el = r.solution.body_elements(r.t_at_e2_min / r.solution.units.time, BODY_PAYLOAD)
        return {"inclination_rad": el["i_rad"], "eq21_rad": abs(el["periapsis_latitude_rad"]), "e2_min": r.e2_min,
                "true_anomaly_rad": r.f_at_e2_min}
    sol = solve(fb)
    e2, f = sol.extremum(K.Q_PAYLOAD_ECC, -1.0)
    y = sol.state_at(f)
    pos, vel, el = np.empty(3), np.empty(3), np.empty(7)
    K.body_state(f, y, sol.p, BODY_PAYLOAD, pos, vel)
    K.orbital_elements(pos, vel, K.gravitational_parameter(sol.p), el)
    return {"inclination_rad": float(el[2]), "eq21_rad": float(abs(el[6])), "e2_min": float(e2),
            "true_anomaly_rad": float(f)}


def release_inclination(planet, theta0_deg, rate_deg_s, phi0_deg, tether_mass, length_m=None,
                        gravity="second-order"):
    """(payload inclination at its min-e2 point (rad, from h), that min e2)."""
    r = release_orbit(planet, theta0_deg, rate_deg_s, phi0_deg, tether_mass, length_m, gravity)
    return r["inclination_rad"], r["e2_min"]


def element_histories(planet, history, tether_mass, gravity="second-order", samples=1201) -> dict:
    """Fig. 14: inclination (deg, from h) and eccentricity of both end masses against the centre
    of mass's true anomaly, from (theta0, rate0, phi0, phi-rate0) in deg and deg/s."""
    fb = _flyby(planet, *history[:2], None, tether_mass, *history[2:])
    if gravity == "exact":   # sampled uniformly in time; the actual centre of mass's anomaly
        from ..core.exact_gravity import solve_exact
        s = solve_exact(fb, None, "exact")
        ts = np.linspace(0.0, s.ts[-1], samples)
        hist = {"true_anomaly_deg": np.degrees([s.true_anomaly(t) for t in ts])}
        for name, body in (("payload", BODY_PAYLOAD), ("main", BODY_MAIN)):
            els = [s.body_elements(t, body) for t in ts]
            hist[f"{name}_inclination_deg"] = np.degrees([e["i_rad"] for e in els])
            hist[f"{name}_eccentricity"] = np.array([e["e"] for e in els])
        return hist
    sol = solve(fb)
    fs = np.linspace(sol.f_start, sol.f_end, samples)
    hist = {"true_anomaly_deg": np.degrees(fs)}
    mu = K.gravitational_parameter(sol.p)
    for name, body in (("payload", BODY_PAYLOAD), ("main", BODY_MAIN)):
        i_arr, e_arr = np.empty(len(fs)), np.empty(len(fs))
        for n, f in enumerate(fs):
            y = sol.state_at(f)
            pos, vel, el = np.empty(3), np.empty(3), np.empty(7)
            K.body_state(f, y, sol.p, body, pos, vel)
            K.orbital_elements(pos, vel, mu, el)
            i_arr[n], e_arr[n] = math.degrees(el[2]), el[1]
        hist[f"{name}_inclination_deg"] = i_arr
        hist[f"{name}_eccentricity"] = e_arr
    return hist


def inclination_map(planet, rate_deg_s, tether_mass, out_dir, *, theta_step_deg=5.0, phi_max_deg=20.0,
                    phi_step_deg=1.0, history=(110.0, 0.16, 10.0, 0.0), paper_point=(95.0, 13.0),
                    gravity="second-order") -> dict:
    from ..core.exact_gravity import GRAVITY_MODELS, gravity_model

    gravity = GRAVITY_MODELS[gravity_model(gravity)]
    out = ensure_writable_dir(Path(out_dir), "out")
    _check_initial(0.0, rate_deg_s, tether_mass)
    schema.ARGUMENTS["inclination_theta_step_deg"].within(theta_step_deg, "theta_step_deg")
    schema.ARGUMENTS["phi_step_deg"].within(phi_step_deg)
    errors.cost("theta_step_deg/phi_step_deg", (theta_step_deg, phi_step_deg),
                180.0 / errors.positive("theta_step_deg", theta_step_deg)
                * 90.0 / errors.positive("phi_step_deg", phi_step_deg), 1e6, "flybys")
    thetas = np.arange(0.0, 180.0 + 1e-9, errors.positive("theta_step_deg", theta_step_deg))
    phis = np.arange(0.0, schema.ARGUMENTS["phi_max_deg"].within(phi_max_deg) + 1e-9,
                     errors.positive("phi_step_deg", phi_step_deg))
    inc = np.empty((len(phis), len(thetas)))
    e2 = np.empty_like(inc)
    for a, ph in enumerate(phis):
        for b, th in enumerate(thetas):
            inc[a, b], e2[a, b] = release_inclination(planet, th, rate_deg_s, ph, tether_mass, None, gravity)
    np.savez(out / "inclination_map.npz", thetas_deg=thetas, phis_deg=phis, inclination_rad=inc, e2_min=e2)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 5))
    TH, PH = np.meshgrid(thetas, phis)
    cs = ax.contourf(TH, PH, np.degrees(inc), levels=20, cmap="magma")
    fig.colorbar(cs, ax=ax, label="payload inclination change at release [deg]")
    ax.contour(TH, PH, e2, levels=[DESIGN_MARGIN_ECCENTRICITY], colors="c", linewidths=1.2)
    ax.plot([], [], "c-", label=f"capture boundary (min e2 = {DESIGN_MARGIN_ECCENTRICITY})")
    point = release_orbit(planet, paper_point[0], rate_deg_s, paper_point[1], tether_mass, None, gravity)
    ax.plot(*paper_point, "w*", ms=12, mec="k",
            label=f"({paper_point[0]:g}°, {paper_point[1]:g}°): i from h {math.degrees(point['inclination_rad']):.2f}°, "
                  f"eq (21) {math.degrees(point['eq21_rad']):.2f}°")
    ax.set_xlabel("initial in-plane angle θ0 [deg]")
    ax.set_ylabel("initial out-of-plane angle φ0 [deg]")
    ax.legend(fontsize=8)
    ax.set_title(f"{planet.capitalize()}: inclination change at the optimum release point, "
                 f"dθ/dt0 = {rate_deg_s:g} deg/s (Fig. 13)" + (", exact gravity" if gravity == "exact" else ""))
    fig.tight_layout()
    png13 = save_figure(fig, out / "inclination_map.png")
    plt.close(fig)
    # Fig. 14: histories of inclination and eccentricity of both end masses
    th, rt, ph, phr = history
    hist = element_histories(planet, history, tether_mass, gravity)
    write_table(out / "histories.csv", hist)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 7), sharex=True)
    for name, c in (("payload", "C0"), ("main", "C1")):
        a1.plot(hist["true_anomaly_deg"], hist[f"{name}_inclination_deg"], c, label=name)
        a2.plot(hist["true_anomaly_deg"], hist[f"{name}_eccentricity"], c, label=name)
    a2.axhline(DESIGN_MARGIN_ECCENTRICITY, color="k", lw=0.8, ls="--")
    a1.set_ylabel("orbit inclination [deg]")
    a2.set_ylabel("orbit eccentricity")
    a2.set_xlabel("true anomaly of the centre of mass [deg]")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{planet.capitalize()}: (θ0, dθ/dt0, φ0, dφ/dt0) = ({th:g} deg, {rt:g} deg/s, {ph:g} deg, "
                 f"{phr:g}) (Fig. 14)" + (", exact gravity" if gravity == "exact" else ""))
    fig.tight_layout()
    png14 = save_figure(fig, out / "histories.png")
    plt.close(fig)
    res = {"planet": planet, "gravity": gravity, "figures": [str(png13), str(png14)],
           "max_inclination_deg_where_captured": float(np.degrees(np.max(np.where(e2 < DESIGN_MARGIN_ECCENTRICITY, inc, 0.0)))),
           "history_max_payload_inclination_deg": float(np.max(hist["payload_inclination_deg"])),
           "paper_point": {"theta0_deg": paper_point[0], "phi0_deg": paper_point[1],
                           "inclination_h_deg": math.degrees(point["inclination_rad"]),
                           "inclination_eq21_deg": math.degrees(point["eq21_rad"]), "e2_min": point["e2_min"]}}
    write_json(out / "inclination.json", res)
    return res


# --- Fig. 5 ----------------------------------------------------------------------------
def propellant_chart(rows: list, out_dir) -> dict:
    out = ensure_writable_dir(Path(out_dir), "out")
    plt = _plt()
    names = [r["planet"] for r in rows]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ps = data.paper_system()
    lengths = sorted({f"{r['length_km']:g}" for r in rows if r.get("length_km") is not None})
    ax.bar(x - 0.2, [r["tether_mass_kg"] or 0 for r in rows], 0.4,
           label=f"tether (optimum, {', '.join(lengths) or f'{ps.length / 1e3:g}'} km)")
    ax.bar(x + 0.2, [r["m_prop_kg"] for r in rows], 0.4, label=f"chemical propellant, Isp {ps.specific_impulse:g} s")
    ax.set_xticks(x, [n.capitalize() for n in names])
    ax.set_ylabel(f"mass for an {ps.payload_mass:g}-kg payload capture [kg]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    ax.set_title("Tether mass against propellant mass (Fig. 5)")
    fig.tight_layout()
    png = save_figure(fig, out / "tether_vs_propellant.png")
    plt.close(fig)
    return {"figure": str(png)}
