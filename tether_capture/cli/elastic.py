"""``tether-capture elastic``: an elastic tether: eq (15) with T = EA (l/l0 - 1), and a lumped-mass check."""
from __future__ import annotations

import math

from ..core import schema
from ._common import emit, hill_fields, hill_text, verdict, verdict_status, add_flyby_args, flyby_from_args

NAME = "elastic"
HELP = "an elastic tether: eq (15) with T = EA (l/l0 - 1), and a lumped-mass check"


def add_arguments(el):
    add_flyby_args(el)
    el.add_argument("--young-gpa", type=float, default=100.0, help="Young's modulus E, at most 1e4 GPa (default 100 GPa)")
    el.add_argument("--damping-ratio", type=float, default=1e-3, help="axial damping ratio (default 0.001)")
    el.add_argument("--tabulated", choices=schema.TABULATED_LENGTHS, default=schema.SCENARIO["tabulated_length"].default,
                    help="the tether length is the settled length at the start (default) or the rest length")
    el.add_argument("--start", choices=schema.ELASTIC_STARTS, default=schema.SCENARIO["elastic_start"].default)
    el.add_argument("--segments", type=int, default=0,
                    help="also run the lumped-mass chain with N segments, 1..64 (default 0: no chain)")
    el.add_argument("--tether-mass-kg", type=float, default=None,
                    help="tether mass (default: sized for the elastic tether, eqs 30-31)")


def main(args):
    from ..core import errors
    from ..core.elastic import Elasticity, simulate_elastic, size_elastic
    from ..core.lumped import simulate_lumped

    if args.gravity == "exact" and args.segments:     # the lumped chain flies the paper's gravity
        raise errors.InputError("segments", args.segments, "0 with --gravity exact (the lumped-mass chain has the "
                                                           "paper's second-order gravity)")
    flyby, ps, _ = flyby_from_args(args)
    el = Elasticity(args.young_gpa * 1e9, args.damping_ratio, args.tabulated, args.start)
    if args.tether_mass_kg is None:
        r = size_elastic(flyby, ps.material, el, args.rtol, args.atol, integrator=args.integrator,
                         gravity=args.gravity)
    else:
        r = simulate_elastic(flyby, ps.material, el, args.tether_mass_kg, args.rtol, args.atol,
                             integrator=args.integrator, gravity=args.gravity)
    from .. import data
    from ..core.elastic import released_payload
    payload, validity = released_payload(r, data.heliocentric(args.planet))
    hill = hill_fields(args.planet, payload["apoapsis_m"])
    v = verdict(args, r.e2_min, hill, validity, payload)
    out = {"planet": args.planet.lower(), "integrator": args.integrator, "gravity": args.gravity,
           "young_gpa": args.young_gpa,
           "damping_ratio": args.damping_ratio, "tabulated": args.tabulated, "start": args.start, "tether_mass_kg": r.tether_mass,
           "diameter_mm": r.diameter * 1e3, "sized": args.tether_mass_kg is None, "e2_min": r.e2_min,
           "f_at_e2_min_deg": math.degrees(r.f_at_e2_min), "tension_eq29_max_n": r.tension_max,
           "tension_cm_max_n": r.tension_cm_max, "spring_tension_max_n": r.spring_tension_max, "break_load_n": r.break_load,
           "rest_length_m": r.rest_length, "start_length_m": r.length_start, "length_max_m": r.length_max,
           "strain_max": r.strain_max, **v.as_dict(), "capture": args.capture, **hill}
    text = (f"{args.planet.capitalize()} elastic tether, E = {args.young_gpa:g} GPa, {args.start} start, "
            f"{'exact gravity (centre of mass free), ' if args.gravity == 'exact' else ''}tabulated length {args.tabulated}: mt = {r.tether_mass:.2f} kg\n"
            f"  rest length {r.rest_length / 1e3:.3f} km, start {r.length_start / 1e3:.3f} km, longest "
            f"{r.length_max / 1e3:.3f} km (strain {r.strain_max * 100:.2f} %)\n"
            f"  min e2 = {r.e2_min:.6f} ({v.reason}: --capture {args.capture}); "
            f"peak tension {r.tension_cm_max:.1f} N at the centre of mass (eq 29 {r.tension_max:.1f} N without the "
            f"axial inertia; spring {r.spring_tension_max:.1f} N, the tether's mean), break load "
            f"{r.break_load:.1f} N\n  {hill_text(hill)}")
    if args.segments:
        c = simulate_lumped(flyby, ps.material, el, args.segments, tether_mass=r.tether_mass,
                            integrator=args.integrator)
        out["lumped"] = {"segments": c.segments, "e2_min": c.e2_min, "tension_max_n": c.tension_max,
                         "e2_difference": c.e2_min - r.e2_min}
        text += (f"\n  lumped-mass chain, {c.segments} segments: min e2 = {c.e2_min:.6f} "
                 f"({c.e2_min - r.e2_min:+.2e}), peak tension {c.tension_max:.1f} N")
    emit(args, out, text)
    return verdict_status(v)
