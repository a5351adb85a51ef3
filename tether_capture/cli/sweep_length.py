"""``tether-capture sweep-length``: Figs. 6-8: optimum mass, θ0 and rate against tether length."""
from __future__ import annotations

import math
from pathlib import Path

from ._common import EXIT_OK, EXIT_INTERRUPTED, strict_number, emit, add_grid_args, grid_kw, with_search_errors

NAME = "sweep-length"
HELP = "Figs. 6-8: optimum mass, θ0 and rate against tether length"


def add_arguments(sw):
    sw.add_argument("--planet", default="all")
    sw.add_argument("--lengths-km", default="100:140:5", help="FROM:TO:STEP or a comma list (default 100:140:5)")
    add_grid_args(sw)


def main(args):
    from ..analysis import maps, search as S

    lengths = _parse_lengths(args.lengths_km)
    out = Path(args.out) if args.out else Path("out") / f"sweep_{args.planet.lower()}"
    bar = None if args.no_progress else S.Progress(int(round(360 / args.theta_step_deg)), "sweep")
    res = with_search_errors(lambda stop: maps.sweep_length(
        args.planet.lower(), lengths, out, grid_kw=grid_kw(args), scheduler=args.scheduler,
        workers=args.workers, progress=bar, interrupt=stop), args)
    if bar:
        bar.close()
    if res is None:
        return getattr(args, "interrupted_status", EXIT_INTERRUPTED)
    emit(args, res, S.table_text(res["rows"]) + f"\nwrote {res['csv']}, {res['figure']}")
    return EXIT_OK


def _parse_lengths(text):
    from ..core import InputError
    from ..core import errors
    try:
        if ":" in text:
            a, b, c = (strict_number(x.strip(), float) for x in text.split(":"))
            if not (c > 0 and b >= a and math.isfinite(a) and math.isfinite(b)):
                raise ValueError
            errors.cost("lengths_km", text, (b - a) / c + 1, 1000, "lengths")
            return [round(a + k * c, 9) for k in range(int(math.floor((b - a) / c + 1e-9)) + 1)]
        out = [strict_number(x.strip(), float) for x in text.split(",") if x.strip()]
        errors.cost("lengths_km", text, len(out), 1000, "lengths")
        if not out:
            raise ValueError
        return out
    except ValueError:
        raise InputError("lengths_km", text, "FROM:TO:STEP with STEP > 0 and TO >= FROM, or a comma list") from None
