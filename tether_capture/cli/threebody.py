"""``tether-capture threebody``: the released payload in the Sun-planet restricted three-body problem."""
from __future__ import annotations

from pathlib import Path

from ._common import EXIT_OK, add_integrator_arg, emit

NAME = "threebody"
HELP = "the released payload in the Sun-planet restricted three-body problem"


def add_arguments(tb):
    tb.add_argument("--planet", required=True)
    tb.add_argument("--theta0-deg", type=float, required=True)
    tb.add_argument("--rate0-deg-s", type=float, required=True)
    tb.add_argument("--orbits", type=float, default=10.0, help="two-body periods of the released orbit (default 10)")
    tb.add_argument("--orientations", type=int, default=12, help="apse-line orientations against the Sun (default 12)")
    tb.add_argument("--out", default=None, help="output directory (default out/threebody_<planet>)")
    tb.add_argument("--json", action="store_true")
    add_integrator_arg(tb)


def main(args):
    from ..analysis.beyond import run_threebody
    from ..outputs import ensure_writable_dir

    out = ensure_writable_dir(Path(args.out) if args.out else Path("out") / f"threebody_{args.planet.lower()}", "out")
    res = run_threebody(args.planet.lower(), args.theta0_deg, args.rate0_deg_s, out, args.orbits, args.orientations,
                         args.integrator)
    apo = "unbound" if res["apoapsis_hill"] is None else f"{res['apoapsis_hill']:.3f} Hill radii"
    text = (f"{args.planet.capitalize()} θ0 = {args.theta0_deg:g}°, θ̇0 = {args.rate0_deg_s:g} deg/s: min e2 "
            f"{res['e2_min']:.5f}, apoapsis {apo}; over {res['orbits']:g} orbits in {res['orientations']} "
            f"orientations: escaped {res['escaped']}, hit the planet {res['impacted']}, bound {res['bound']} "
            f"(farthest {res['max_distance_hill']:.2f} r_H, Jacobi drift {res['jacobi_drift_max']:.1e})\n"
            f"  stable (apoapsis <= {res['hill_fraction']:g} r_H): {'yes' if res['stable'] else 'no'}; survives "
            f"(no escape, nothing below {res['clearance_radius_km']:,.0f} km): "
            f"{'yes' if res['survives'] else 'no'}\n"
            + "".join(f"  +{r['rotation_from_hohmann_deg']:5.1f} deg: {r['outcome']:8s} after "
                      f"{r['orbits_completed']:.2f} orbits; stable {'yes' if r['stable'] else 'no'}, survives "
                      f"{'yes' if r['survives'] else 'no'}\n" for r in res["runs"])
            + f"  wrote {res['figure']}, {res['summary_file']}")
    emit(args, res, text)
    return EXIT_OK
