"""``tether-capture map``: contour (Fig. 9), sensitivity (Fig. 12), inclination (Figs. 13-14), propellant (Fig. 5)."""
from __future__ import annotations

from pathlib import Path

from ._common import (EXIT_OK, EXIT_INTERRUPTED, Parser, emit, add_grid_args, add_gravity_arg, grid_kw,
                      with_search_errors)

NAME = "map"
HELP = "maps: contour (Fig. 9), sensitivity (Fig. 12), inclination (Figs. 13-14), propellant (Fig. 5)"


def add_arguments(mp):
    msub = mp.add_subparsers(dest="map_command", required=True, parser_class=Parser)
    mc = msub.add_parser("contour", help="Fig. 9: tether mass contours with the capture boundary")
    mc.add_argument("--planet", default="venus")
    mc.add_argument("--length-km", type=float, default=100.0)
    add_grid_args(mc)
    ms = msub.add_parser("sensitivity", help="Fig. 12: min e2 against θ0 and against the rate")
    ms.add_argument("--planet", default="venus")
    ms.add_argument("--theta0-deg", type=float, default=95.0)
    ms.add_argument("--rate0-deg-s", type=float, default=0.16)
    ms.add_argument("--tether-mass-kg", type=float, default=37.1)
    ms.add_argument("--theta-step-deg", type=float, default=0.5)
    ms.add_argument("--rate-step-deg-s", type=float, default=0.001)
    ms.add_argument("--out", default=None)
    ms.add_argument("--json", action="store_true")
    add_gravity_arg(ms)
    mi = msub.add_parser("inclination", help="Figs. 13-14: inclination change over (θ0, φ0), and histories")
    mi.add_argument("--planet", default="venus")
    mi.add_argument("--rate0-deg-s", type=float, default=0.16)
    mi.add_argument("--tether-mass-kg", type=float, default=37.1)
    mi.add_argument("--theta-step-deg", type=float, default=5.0)
    mi.add_argument("--phi-max-deg", type=float, default=20.0)
    mi.add_argument("--phi-step-deg", type=float, default=1.0)
    mi.add_argument("--out", default=None)
    mi.add_argument("--json", action="store_true")
    add_gravity_arg(mi)
    mq = msub.add_parser("propellant", help="Fig. 5: optimum tether mass against propellant, every planet")
    mq.add_argument("--length-km", type=float, default=100.0)
    add_grid_args(mq)


def main(args):
    from ..analysis import maps, search as S

    kind = args.map_command
    out = Path(args.out) if args.out else Path("out") / f"map_{kind}_{getattr(args, 'planet', 'all')}"
    if kind in ("contour", "propellant"):
        bar = None if args.no_progress else S.Progress(int(round(360 / args.theta_step_deg)), kind)
        if kind == "contour":
            res = with_search_errors(lambda stop: maps.contour_map(
                args.planet.lower(), args.length_km, out, grid_kw=grid_kw(args), scheduler=args.scheduler,
                workers=args.workers, progress=bar, interrupt=stop), args)
        else:
            def job(stop):
                grid = S.make_grid("all", args.length_km, **grid_kw(args))
                tables = S.run_search(grid, out / "search", scheduler=args.scheduler, workers=args.workers,
                                      progress=bar, interrupt=stop)
                rows = S.summary(grid, tables)
                r = maps.propellant_chart(rows, out)
                r["results"] = rows
                return r
            res = with_search_errors(job, args)
        if bar:
            bar.close()
        if res is None:
            return getattr(args, "interrupted_status", EXIT_INTERRUPTED)
    elif kind == "sensitivity":
        res = maps.sensitivity(args.planet.lower(), args.theta0_deg, args.rate0_deg_s, args.tether_mass_kg, out,
                               theta_step_deg=args.theta_step_deg, rate_step_deg_s=args.rate_step_deg_s,
                               gravity=args.gravity)
    else:
        res = maps.inclination_map(args.planet.lower(), args.rate0_deg_s, args.tether_mass_kg, out,
                                   theta_step_deg=args.theta_step_deg, phi_max_deg=args.phi_max_deg,
                                   phi_step_deg=args.phi_step_deg, gravity=args.gravity)
    files = res.get("figures") or [res.get("figure")]
    emit(args, res, "\n".join(f"wrote {f}" for f in files if f))
    return EXIT_OK
