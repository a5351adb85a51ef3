"""The ``tether-capture`` command line: parse, validate, call the core, print.

Every command takes ``--json`` and then prints exactly one JSON object on
stdout. Bad input prints one line ``tether-capture: error: ...`` naming the
parameter and its allowed range on stderr and exits with status 2.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

EXIT_OK = 0
EXIT_FAILED = 1        # the run worked but its goal was not met (e.g. no capture)
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit status 2."""

    def error(self, message):
        raise UsageError(message)


def _add_flyby_args(ap, rate_required=True):
    ap.add_argument("--planet", required=True, help="venus, earth, mars, jupiter, saturn, uranus, neptune")
    ap.add_argument("--theta0-deg", type=float, required=True, help="initial in-plane libration angle")
    ap.add_argument("--rate0-deg-s", type=float, required=rate_required, default=0.0,
                    help="initial in-plane libration rate dθ/dt (relative to the local vertical)")
    ap.add_argument("--length-km", type=float, default=None, help="tether length (default: Table 1, 100 km)")
    ap.add_argument("--phi0-deg", type=float, default=0.0, help="initial out-of-plane angle, (-90, 90)")
    ap.add_argument("--phi-rate0-deg-s", type=float, default=0.0, help="initial out-of-plane rate")
    ap.add_argument("--main-mass-kg", type=float, default=None, help="m1 (default: Table 1, 8000 kg)")
    ap.add_argument("--payload-mass-kg", type=float, default=None, help="m2 (default: Table 1, 800 kg)")
    ap.add_argument("--strength-pa", type=float, default=None, help="sigma_ut (default 4 GPa)")
    ap.add_argument("--density-kg-m3", type=float, default=None, help="rho (default 970 kg/m^3)")
    ap.add_argument("--safety-factor", type=float, default=None, help="F >= 1 (default 1.5)")
    ap.add_argument("--v-inf-km-s", type=float, default=None, help="override Table 2's v_inf")
    ap.add_argument("--periapsis-km", type=float, default=None, help="override Table 2's r_p")
    ap.add_argument("--mu-m3-s2", type=float, default=None, help="override Table 2's mu")
    ap.add_argument("--integrator", choices=("compiled", "scipy"), default="compiled")
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--atol", type=float, default=1e-9)
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def build_parser():
    ap = _Parser(prog="tether-capture", description="Tethered planetary capture: simulation, sizing, ROS 2 node suite.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)

    a = sub.add_parser("arrival", help="Table 2: arrival conditions and chemical propellant (eqs 35-37)")
    a.add_argument("--json", action="store_true")

    s = sub.add_parser("simulate", help="one flyby at fixed length; trajectory, summary, figure")
    _add_flyby_args(s)
    g = s.add_mutually_exclusive_group()
    g.add_argument("--line-density-kg-km", type=float, default=None, help="tether mass per length (default 0)")
    g.add_argument("--diameter-mm", type=float, default=None, help="tether diameter, Table 1 material")
    s.add_argument("--out", default=None, help="output prefix (default: out/simulate_<planet>)")
    s.add_argument("--format", choices=("csv", "npz"), default="csv", help="trajectory file format")
    s.add_argument("--samples", type=int, default=1001, help="trajectory samples, uniform in true anomaly")
    s.add_argument("--no-plot", action="store_true", help="skip the PNG figure")

    z = sub.add_parser("size", help="tether sizing for one initial condition (eqs 30-31)")
    _add_flyby_args(z)

    r = sub.add_parser("run", help="a scenario through the ROS 2 node suite, in one process")
    r.add_argument("scenario", help="a scenario file (ROS params YAML), e.g. config/scenarios/table3_venus.yaml")
    r.add_argument("--no-controller", action="store_true", help="leave tension_command to an outside node")
    r.add_argument("--mode", choices=("lockstep", "free_run"), default=None, help="override the scenario's mode")
    r.add_argument("--step-s", type=float, default=None, help="override the scenario's step")
    r.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID for this run")
    r.add_argument("--no-progress", action="store_true")
    r.add_argument("--json", action="store_true")

    for name, mod in _EXTENSIONS:
        mod_register = _import(mod).register
        mod_register(sub)
    return ap


# Commands that live in their own modules (they import heavier things).
_EXTENSIONS: list = []


def _import(name):
    import importlib
    return importlib.import_module(name)


def _emit(args, obj, text):
    if getattr(args, "json", False):
        print(json.dumps(obj, allow_nan=False))
    else:
        print(text)


def flyby_from_args(args):
    """The Flyby that --planet/--theta0-deg/... describe (Table 1 for the rest)."""
    from dataclasses import replace

    from . import data
    from .core import Arrival, Flyby, InitialConditions, Material, errors

    ps = data.paper_system()
    arrival = data.arrival(args.planet)
    if args.v_inf_km_s is not None or args.periapsis_km is not None or args.mu_m3_s2 is not None:
        arrival = Arrival(
            arrival.mu if args.mu_m3_s2 is None else errors.positive("mu_m3_s2", args.mu_m3_s2),
            arrival.v_infinity if args.v_inf_km_s is None else errors.positive(
                "v_inf_km_s (a flyby needs a hyperbolic arrival)", args.v_inf_km_s) * 1e3,
            arrival.periapsis_radius if args.periapsis_km is None else errors.positive(
                "periapsis_km", args.periapsis_km) * 1e3)
    material = Material(
        ps.material.strength if args.strength_pa is None else args.strength_pa,
        ps.material.density if args.density_kg_m3 is None else args.density_kg_m3,
        ps.material.safety_factor if args.safety_factor is None else args.safety_factor)
    ps = replace(ps, material=material,
                 main_mass=ps.main_mass if args.main_mass_kg is None else errors.positive(
                     "main_mass_kg", args.main_mass_kg),
                 payload_mass=ps.payload_mass if args.payload_mass_kg is None else errors.positive(
                     "payload_mass_kg", args.payload_mass_kg))
    length = ps.length if args.length_km is None else errors.positive("length_km", args.length_km) * 1e3
    ic = InitialConditions(
        theta=math.radians(errors.finite("theta0_deg", args.theta0_deg)),
        theta_rate=math.radians(errors.finite("rate0_deg_s", args.rate0_deg_s)),
        phi=math.radians(errors.in_range("phi0_deg", args.phi0_deg, -90.0, 90.0, low_open=True, high_open=True)),
        phi_rate=math.radians(errors.finite("phi_rate0_deg_s", args.phi_rate0_deg_s)))
    return Flyby.hyperbolic(arrival, ps.system(length), ic, ps.asymptote_margin_rad), ps, arrival


def cmd_arrival(args):
    from . import data

    ps = data.paper_system()
    rows = []
    for name in data.planet_names():
        arr = data.arrival(name)
        rows.append({"planet": name, "mu_m3_s2": arr.mu, "v_inf_km_s": arr.v_infinity / 1e3,
                     "periapsis_radius_km": arr.periapsis_radius / 1e3, "e": arr.eccentricity,
                     "delta_v_km_s": arr.capture_delta_v / 1e3,
                     "m_prop_kg": arr.propellant_mass(ps.payload_mass, ps.specific_impulse, ps.standard_gravity)})
    lines = [f"{'planet':8s} {'mu m^3/s^2':>11s} {'v_inf km/s':>10s} {'r_p km':>9s} {'e':>6s} "
             f"{'dv km/s':>8s} {'m_prop kg':>9s}"]
    for r in rows:
        lines.append(f"{r['planet']:8s} {r['mu_m3_s2']:11.3e} {r['v_inf_km_s']:10.2f} "
                     f"{r['periapsis_radius_km']:9,.0f} {r['e']:6.3f} {r['delta_v_km_s']:8.3f} {r['m_prop_kg']:9.1f}")
    _emit(args, {"planets": rows}, "\n".join(lines))
    return EXIT_OK


def cmd_simulate(args):
    from .analysis.trajectory import flyby_figure, trajectory_columns
    from .core import errors, simulate
    from .core.system import area_from_diameter
    from .outputs import ensure_writable_dir, save_figure, write_json, write_table

    flyby, ps, _ = flyby_from_args(args)
    if args.diameter_mm is not None:
        d = errors.non_negative("diameter_mm", args.diameter_mm) * 1e-3
        mt = ps.material.density * area_from_diameter(d) * flyby.system.length
    else:
        lin = 0.0 if args.line_density_kg_km is None else errors.non_negative(
            "line_density_kg_km", args.line_density_kg_km)
        mt = lin * flyby.system.length / 1e3
    flyby = flyby.with_system(flyby.system.with_tether_mass(mt))
    samples = errors.integer_at_least("samples", args.samples, 2)
    out = Path(args.out) if args.out else Path("out") / f"simulate_{args.planet.lower()}"
    ensure_writable_dir(out.parent if out.parent != Path("") else Path("."), "out")
    sol, summ = simulate(flyby, args.integrator, args.rtol, args.atol)
    traj = write_table(out.with_suffix("." + args.format), trajectory_columns(sol, samples))
    result = {
        "planet": args.planet.lower(), "integrator": args.integrator, "captured": summ.captured,
        "e2_min": summ.e2_min, "f_at_e2_min_deg": math.degrees(summ.f_at_e2_min),
        "e1_at_e2_min": summ.e1_at_e2_min,
        "tension_max_n": summ.tension_max, "f_at_tension_max_deg": math.degrees(summ.f_at_tension_max),
        "tension_min_n": summ.tension_min, "tether_mass_kg": mt, "steps": summ.steps,
        "rhs_evaluations": summ.rhs_evaluations, "wall_s": summ.wall_s,
        "f_start_deg": math.degrees(flyby.f_start), "f_end_deg": math.degrees(flyby.f_end),
        "trajectory_file": str(traj),
    }
    if not args.no_plot:
        cols = trajectory_columns(sol, min(samples, 721))
        fig = flyby_figure(cols, f"{args.planet.capitalize()}: θ0 = {args.theta0_deg:g}°, "
                                 f"dθ/dt0 = {args.rate0_deg_s:g} deg/s, mt = {mt:.1f} kg", summ.f_at_e2_min)
        result["figure_file"] = str(save_figure(fig, out.with_suffix(".png")))
    result["summary_file"] = str(out.with_suffix(".json"))
    write_json(out.with_suffix(".json"), result)
    text = (f"{args.planet.capitalize()} flyby, f = {result['f_start_deg']:.2f}° .. {result['f_end_deg']:.2f}°, "
            f"tether {mt:.2f} kg, {args.integrator} integrator\n"
            f"  payload min e2 = {summ.e2_min:.6f} at f = {result['f_at_e2_min_deg']:.3f}°  "
            f"({'captured' if summ.captured else 'not captured'}: threshold 0.995)\n"
            f"  main spacecraft e1 there = {summ.e1_at_e2_min:.6f}\n"
            f"  tension eq (29): max {summ.tension_max:.1f} N at f = {result['f_at_tension_max_deg']:.2f}°, "
            f"min {summ.tension_min:.1f} N\n"
            f"  {summ.steps} steps, {summ.rhs_evaluations} rhs evaluations, {summ.wall_s * 1e3:.3f} ms\n"
            f"  wrote {result['trajectory_file']}, {result['summary_file']}"
            + (f", {result['figure_file']}" if "figure_file" in result else ""))
    _emit(args, result, text)
    return EXIT_OK


def sizing_dict(r) -> dict:
    return {"diameter_mm": r.diameter * 1e3, "tether_mass_kg": r.tether_mass, "e2_min": r.e2_min,
            "f_at_e2_min_deg": math.degrees(r.f_at_e2_min), "tension_max_n": r.tension_max,
            "f_at_tension_max_deg": math.degrees(r.f_at_tension_max), "tension_min_n": r.tension_min,
            "iterations": r.iterations, "converged": r.converged, "captured": r.captured,
            "rhs_evaluations": r.rhs_evaluations, "wall_s": r.wall_s}


def cmd_size(args):
    from .core import size_tether

    flyby, ps, arr = flyby_from_args(args)
    r = size_tether(flyby, ps.material, args.integrator, args.rtol, args.atol)
    m_prop = arr.propellant_mass(ps.payload_mass, ps.specific_impulse, ps.standard_gravity)
    out = sizing_dict(r)
    out.update({"planet": args.planet.lower(), "m_prop_kg": m_prop,
                "mass_saving_pct": 100.0 * (m_prop - r.tether_mass) / m_prop})
    text = (f"{args.planet.capitalize()}: d = {out['diameter_mm']:.4f} mm, mt = {r.tether_mass:.2f} kg "
            f"({out['mass_saving_pct']:.1f} % saving against {m_prop:.1f} kg of propellant)\n"
            f"  min e2 = {r.e2_min:.6f} at f = {out['f_at_e2_min_deg']:.3f}° "
            f"({'captured' if r.captured else 'NOT captured'}), "
            f"tension {r.tension_min:.1f} .. {r.tension_max:.1f} N, {r.iterations} iterations, "
            f"{r.wall_s * 1e3:.2f} ms")
    _emit(args, out, text)
    return EXIT_OK


def cmd_run(args):
    from .core import errors
    from .scenario import load_scenario

    scen = load_scenario(args.scenario)
    if args.mode is not None:
        scen = scen.with_values(mode=args.mode)
    if args.step_s is not None:
        scen = scen.with_values(step_s=args.step_s)
    if args.domain_id is not None:
        errors.in_range("domain_id", args.domain_id, 0, 232)
    from .ros.bringup import run_suite, summary_dict

    bar = _progress_bar(scen, args)
    try:
        result = run_suite(scen, builtin_controller=not args.no_controller, domain_id=args.domain_id,
                           progress=bar.update_state if bar else None)
    finally:
        if bar:
            bar.close()
    out = summary_dict(result)
    out["scenario"] = str(args.scenario)
    if result.start_failed:
        msg = "tether-capture: run did not start: no controller answered (is the outside controller running?)"
        return _finish_run(args, out, msg, EXIT_FAILED)
    lines = [f"{Path(args.scenario).name}: {result.steps} steps in {result.wall_s:.2f} s "
             f"({out['steps_per_s']:.0f} steps/s, {scen['mode']})"]
    rel = out["release"]
    if rel is not None:
        lines.append(f"  release at step {rel['step']}, t = {rel['time_s']:.1f} s, f = {rel['true_anomaly_deg']:.3f} deg, "
                     f"tension {rel['tension_cm_n']:.1f} N")
        for name in ("payload", "main"):
            b = rel[name]
            apo = "unbound" if b["apoapsis_m"] is None else f"apoapsis {b['apoapsis_m'] / 1e3:,.0f} km"
            lines.append(f"  {name:8s} e = {b['e']:.6f}, a = {b['a_m'] / 1e3:,.1f} km, i = {b['i_deg']:.4f} deg, "
                         f"periapsis {b['periapsis_m'] / 1e3:,.1f} km, {apo}")
    else:
        lines.append("  no release: the payload's eccentricity never met the release policy")
    if result.fault:
        lines.append(f"  FAULT: {result.fault_name}")
    lines.append("  CAPTURED" if result.captured else "  NOT captured")
    return _finish_run(args, out, "\n".join(lines), EXIT_OK if result.captured else EXIT_FAILED)


def _finish_run(args, out, text, code):
    if args.json:
        print(json.dumps(out, allow_nan=False))
    else:
        print(text)
    return code


class _Bar:
    def __init__(self, total):
        from tqdm import tqdm
        self.bar = tqdm(total=total, unit="step", file=sys.stderr, mininterval=0.5, dynamic_ncols=True)
        self.last = 0

    def update_state(self, s):
        if s.step - self.last >= 200 or s.finished:
            self.bar.update(s.step - self.last)
            self.last = s.step

    def close(self):
        self.bar.close()


def _progress_bar(scen, args):
    if args.no_progress:
        return None
    from .incore import make_stepper
    return _Bar(make_stepper(scen).n_steps)


COMMANDS = {"arrival": cmd_arrival, "simulate": cmd_simulate, "size": cmd_size, "run": cmd_run}


def main(argv=None) -> int:
    from .core import InputError, IntegrationError

    try:
        ap = build_parser()
        args = ap.parse_args(argv)
        handler = COMMANDS.get(args.command) or args.handler
        return int(handler(args))
    except UsageError as exc:
        print(f"tether-capture: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except InputError as exc:
        print(f"tether-capture: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except IntegrationError as exc:
        print(f"tether-capture: integration failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("tether-capture: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
