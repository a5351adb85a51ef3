"""``tether-capture search``: Table 3: exhaustive search for the minimum tether mass."""
from __future__ import annotations

import signal
import time
from pathlib import Path

from ..core import schema
from ._common import (EXIT_OK, emit, fail, StopOnSignal, add_capture_args, add_gravity_arg, add_integrator_arg,
                      capture_rule, survival_orbits)

NAME = "search"
HELP = "Table 3: exhaustive search for the minimum tether mass"


def add_arguments(se):
    se.add_argument("--planet", default="all", help="a planet or 'all'")
    se.add_argument("--length-km", type=float, default=100.0)
    se.add_argument("--theta-step-deg", type=float, default=5.0)
    se.add_argument("--rate-step-deg-s", type=float, default=0.01)
    se.add_argument("--rate-max-deg-s", type=float, default=0.40)
    se.add_argument("--rate-min-deg-s", type=float, default=0.0)
    add_integrator_arg(se)
    se.add_argument("--workers", type=int, default=None, help="grid rows computed at once (default: all cores): threads of this process "
                    "on the compiled second-order path, processes on the others")
    se.add_argument("--scheduler", default=None, help="a Dask scheduler address (tcp://host:8786)")
    se.add_argument("--out", default=None, help="output directory (default out/search_<planet>_<length>km)")
    se.add_argument("--fresh", action="store_true", help="discard finished chunks in --out")
    se.add_argument("--no-progress", action="store_true")
    se.add_argument("--json", action="store_true")
    add_capture_args(se)
    add_gravity_arg(se)


def main(args):
    from ..analysis import search as S
    from ..core import errors
    from ..outputs import write_json

    if args.workers is not None:
        errors.integer_at_least("workers", args.workers, 1)
    grid = S.make_grid(args.planet.lower(), args.length_km, args.theta_step_deg, args.rate_step_deg_s,
                       args.rate_max_deg_s, args.rate_min_deg_s, args.integrator, args.gravity)
    out_dir = Path(args.out) if args.out else Path("out") / f"search_{args.planet.lower()}_{args.length_km:g}km"
    bar = None if args.no_progress else S.Progress(len(grid.thetas_deg))
    stop = StopOnSignal()
    t0 = time.perf_counter()
    try:
        tables = S.run_search(grid, out_dir, scheduler=args.scheduler, workers=args.workers,
                              progress=bar, interrupt=stop, fresh=args.fresh)
    except S.SearchInterrupted as exc:
        return fail(f"tether-capture: search stopped: {exc}; run the same command again to resume",
                     128 + (stop.signum or signal.SIGINT), args.json, interrupted=True)
    finally:
        stop.restore()
        if bar:
            bar.close()
    wall = time.perf_counter() - t0
    crit, k = capture_rule(args)
    rows = S.summary(grid, tables, crit, k, survival_orbits(args))
    grid_file = S.write_grid(out_dir, grid, tables)
    result = {"results": rows, "points": grid.points, "wall_s": wall, "grid_file": str(grid_file),
              "out_dir": str(out_dir), "capture": crit, "hill_fraction": k, "gravity": grid.gravity}
    write_json(out_dir / "summary.json", result)
    emit(args, result, f"capture rule: {crit}" + (f" (apoapsis <= {k:g} Hill radii)" if crit == "stable" else "")
         + (", exact gravity (centre of mass free)" if grid.gravity == "exact" else "")
          + "\n" + S.table_text(rows) + f"\n{grid.points} points in {wall:.1f} s; wrote {grid_file}, "
                                             f"{out_dir / 'summary.json'}")
    return EXIT_OK
