"""``tether-capture simulate``: one flyby at fixed length; trajectory, summary, figure."""
from __future__ import annotations

import math
import time
from pathlib import Path

from ..core import schema
from ._common import (emit, hill_fields, hill_text, verdict, verdict_status, add_flyby_args, flyby_from_args,
                      exact_dict)

NAME = "simulate"
HELP = "one flyby at fixed length; trajectory, summary, figure"


def add_arguments(s):
    add_flyby_args(s)
    g = s.add_mutually_exclusive_group()
    g.add_argument("--line-density-kg-km", type=float, default=None, help="tether mass per length (default 0)")
    g.add_argument("--diameter-mm", type=float, default=None, help="tether diameter, Table 1 material")
    s.add_argument("--out", default=None, help="output prefix (default: out/simulate_<planet>); a directory "
                   "(an existing one, or a path ending in /) gets simulate_<planet>.* inside it")
    s.add_argument("--format", choices=schema.TRAJECTORY_FORMATS, default=schema.TRAJECTORY_FORMATS[0], help="trajectory file format")
    s.add_argument("--samples", type=int, default=1001, help="trajectory samples, uniform in true anomaly")
    s.add_argument("--no-plot", action="store_true", help="skip the PNG figure")


def main(args):
    flyby, ps, _ = flyby_from_args(args)     # first: a refusal comes before the compiled core loads

    from ..analysis.trajectory import flyby_figure, trajectory_columns
    from .. import data
    from ..core import BODY_PAYLOAD, body_elements, simulate
    from ..core.flyby import validity
    from ..core.system import area_from_diameter
    from ..outputs import ensure_writable_dir, save_figure, write_json, write_table

    if args.diameter_mm is not None:
        d = args.diameter_mm * 1e-3
        mt = ps.material.density * area_from_diameter(d) * flyby.system.length
    else:
        lin = 0.0 if args.line_density_kg_km is None else args.line_density_kg_km
        mt = lin * flyby.system.length / 1e3
    flyby = flyby.with_system(flyby.system.with_tether_mass(mt))
    samples = args.samples            # in range (cli/_common.py's OPTION_RANGES)
    out = _out_prefix(args.out, f"simulate_{args.planet.lower()}")
    ensure_writable_dir(out.parent if out.parent != Path("") else Path("."), "out")
    if args.gravity == "exact":
        return _simulate_exact(args, flyby, mt, samples, out)
    from ..core._numba_cache import compiled_in_this_process
    # the first call in a process loads the compiled path from the cache (or compiles it, at its
    # first use): the time reported is the same flyby integrated again, warm, the first call apart
    t0 = time.perf_counter()
    simulate(flyby, args.integrator, args.rtol, args.atol)
    first_s = time.perf_counter() - t0
    sol, summ = simulate(flyby, args.integrator, args.rtol, args.atol)
    first_did = "compiling" if compiled_in_this_process() else "loading"
    traj = write_table(out.with_suffix("." + args.format), trajectory_columns(sol, samples))
    payload = body_elements(sol, summ.f_at_e2_min, BODY_PAYLOAD)
    hill = hill_fields(args.planet, payload["apoapsis_m"])
    v = verdict(args, summ.e2_min, hill, validity(sol, summ.f_at_e2_min, data.heliocentric(args.planet),
                                                  summ.tension_min), payload)
    result = {
        "planet": args.planet.lower(), "integrator": args.integrator, **v.as_dict(),
        "capture": args.capture, **hill,
        "e2_min": summ.e2_min, "f_at_e2_min_deg": math.degrees(summ.f_at_e2_min),
        "e1_at_e2_min": summ.e1_at_e2_min,
        "tension_max_n": summ.tension_max, "f_at_tension_max_deg": math.degrees(summ.f_at_tension_max),
        "tension_min_n": summ.tension_min, "tether_mass_kg": mt, "steps": summ.steps,
        "rhs_evaluations": summ.rhs_evaluations, "wall_s": summ.wall_s, "first_call_s": first_s,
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
            f"({v.reason}: --capture {args.capture})\n"
            f"  {hill_text(hill)}\n"
            f"  main spacecraft e1 there = {summ.e1_at_e2_min:.6f}\n"
            f"  tension eq (29): max {summ.tension_max:.1f} N at f = {result['f_at_tension_max_deg']:.2f}°, "
            f"min {summ.tension_min:.1f} N\n"
            f"  {summ.steps} steps, {summ.rhs_evaluations} rhs evaluations, {summ.wall_s * 1e3:.3f} ms"
            f" (the first call, {first_did} the compiled path, {first_s:.2f} s)\n"
            f"  wrote {result['trajectory_file']}, {result['summary_file']}"
            + (f", {result['figure_file']}" if "figure_file" in result else ""))
    emit(args, result, text)
    return verdict_status(v)


def _out_prefix(text, name: str) -> Path:
    """The prefix of the outputs' names: ``text`` itself, or ``name`` inside it when it names a
    directory (an existing one, ``.``, or a path ending in a separator), out/``name`` by default."""
    import os
    if text is None:
        return Path("out") / name
    out = Path(text)
    if out.is_dir() or text.endswith((os.sep, "/")) or out.name in ("", ".", ".."):
        return out / name
    return out


def _simulate_exact(args, flyby, mt, samples, out):
    from .. import data
    from ..core.exact_gravity import simulate_exact
    from ..core.flyby import run_validity
    from ..outputs import write_json, write_table

    r = simulate_exact(flyby, "exact", args.integrator, min(args.rtol, 1e-12), min(args.atol, 1e-12))
    s = r.solution
    traj = write_table(out.with_suffix("." + args.format), s.columns(samples))
    payload = s.body_elements(r.t_at_e2_min / s.units.time)
    hill = hill_fields(args.planet, payload["apoapsis_m"])
    v = verdict(args, r.e2_min, hill, run_validity(flyby, r.f_at_e2_min, data.heliocentric(args.planet),
                                                   r.tension_min, payload["periapsis_m"]), payload)
    result = dict(exact_dict(r), planet=args.planet.lower(), integrator=args.integrator,
                  **v.as_dict(), capture=args.capture, trajectory_file=str(traj),
                  summary_file=str(out.with_suffix(".json")), **hill)
    write_json(out.with_suffix(".json"), result)
    text = (f"{args.planet.capitalize()} flyby, exact gravity (centre of mass free), tether {mt:.2f} kg\n"
            f"  payload min e2 = {r.e2_min:.6f} at f = {result['f_at_e2_min_deg']:.3f}° "
            f"({v.reason}: --capture {args.capture})\n"
            f"  {hill_text(hill)}\n"
            f"  tension at the centre of mass: max {r.tension_max:.1f} N, min {r.tension_min:.1f} N\n"
            f"  wrote {result['trajectory_file']}, {result['summary_file']} (no figure for this model)")
    emit(args, result, text)
    return verdict_status(v)
