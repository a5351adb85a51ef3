"""``tether-capture size``: tether sizing for one initial condition (eqs 30-31)."""
from __future__ import annotations

import math

from ._common import (emit, hill_fields, hill_text, verdict, verdict_status, add_flyby_args, flyby_from_args,
                      exact_dict)

NAME = "size"
HELP = "tether sizing for one initial condition (eqs 30-31)"


def add_arguments(z):
    add_flyby_args(z)


def main(args):
    flyby, ps, arr = flyby_from_args(args)   # first: a refusal comes before the compiled core loads

    from .. import data
    from ..core import BODY_PAYLOAD, body_elements, size_tether
    from ..core.flyby import validity

    if args.gravity == "exact":
        return _size_exact(args, flyby, ps, arr)
    r = size_tether(flyby, ps.material, args.integrator, args.rtol, args.atol)
    m_prop = arr.propellant_mass(ps.payload_mass, ps.specific_impulse, ps.standard_gravity)
    out = sizing_dict(r)
    out["gravity"] = args.gravity
    out["integrator"] = args.integrator
    payload = body_elements(r.solution, r.f_at_e2_min, BODY_PAYLOAD)
    hill = hill_fields(args.planet, payload["apoapsis_m"])
    out.update(hill)
    v = verdict(args, r.e2_min, hill, validity(r.solution, r.f_at_e2_min, data.heliocentric(args.planet),
                                               r.tension_min), payload)
    out.update(v.as_dict())
    out["capture"] = args.capture
    out.update({"planet": args.planet.lower(), "m_prop_kg": m_prop,
                "mass_saving_pct": 100.0 * (m_prop - r.tether_mass) / m_prop})
    text = (f"{args.planet.capitalize()}: d = {out['diameter_mm']:.4f} mm, mt = {r.tether_mass:.2f} kg "
            f"({out['mass_saving_pct']:.1f} % saving against {m_prop:.1f} kg of propellant)\n"
            f"  min e2 = {r.e2_min:.6f} at f = {out['f_at_e2_min_deg']:.3f}° "
            f"({v.reason}: --capture {args.capture}), "
            f"tension {r.tension_min:.1f} .. {r.tension_max:.1f} N, {r.iterations} iterations, "
            f"{r.wall_s * 1e3:.2f} ms\n  {hill_text(hill)}")
    emit(args, out, text)
    return verdict_status(v)


def sizing_dict(r) -> dict:
    return {"diameter_mm": r.diameter * 1e3, "tether_mass_kg": r.tether_mass, "e2_min": r.e2_min,
            "f_at_e2_min_deg": math.degrees(r.f_at_e2_min), "tension_max_n": r.tension_max,
            "f_at_tension_max_deg": math.degrees(r.f_at_tension_max), "tension_min_n": r.tension_min,
            "iterations": r.iterations, "converged": r.converged,
            "rhs_evaluations": r.rhs_evaluations, "wall_s": r.wall_s}


def _size_exact(args, flyby, ps, arr):
    from .. import data
    from ..core.exact_gravity import size_exact
    from ..core.flyby import run_validity

    r = size_exact(flyby, ps.material, "exact", args.integrator, min(args.rtol, 1e-12), min(args.atol, 1e-12))
    m_prop = arr.propellant_mass(ps.payload_mass, ps.specific_impulse, ps.standard_gravity)
    out = exact_dict(r)
    payload = r.solution.body_elements(r.t_at_e2_min / r.solution.units.time)
    hill = hill_fields(args.planet, payload["apoapsis_m"])
    out.update(hill)
    v = verdict(args, r.e2_min, hill, run_validity(flyby, r.f_at_e2_min, data.heliocentric(args.planet),
                                                   r.tension_min, payload["periapsis_m"]), payload)
    out.update(v.as_dict())
    out.update({"capture": args.capture, "integrator": args.integrator,
                "planet": args.planet.lower(), "m_prop_kg": m_prop,
                "mass_saving_pct": 100.0 * (m_prop - r.tether_mass) / m_prop})
    text = (f"{args.planet.capitalize()} (exact gravity, centre of mass free): d = {out['diameter_mm']:.4f} mm, "
            f"mt = {r.tether_mass:.2f} kg ({out['mass_saving_pct']:.1f} % saving against {m_prop:.1f} kg)\n"
            f"  min e2 = {r.e2_min:.6f} at f = {out['f_at_e2_min_deg']:.3f}° "
            f"({v.reason}: --capture {args.capture}), "
            f"tension {r.tension_min:.1f} .. {r.tension_max:.1f} N, {r.iterations} iterations\n  {hill_text(hill)}")
    emit(args, out, text)
    return verdict_status(v)
