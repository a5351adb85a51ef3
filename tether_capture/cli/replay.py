"""``tether-capture replay``: re-run a bag's scenario and compare state by state."""
from __future__ import annotations

import json
import sys

from ._common import EXIT_OK, EXIT_FAILED, emit, jsonable, set_domain_id

NAME = "replay"
HELP = "re-run a bag's scenario and compare state by state"


def add_arguments(rp):
    rp.add_argument("bag")
    rp.add_argument("--rtol", type=float, default=1e-9, help="relative tolerance per field")
    rp.add_argument("--atol", type=float, default=1e-12, help="absolute tolerance per field")
    rp.add_argument("--no-progress", action="store_true")
    rp.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID for the replay")
    rp.add_argument("--json", action="store_true")


def main(args):
    from ..replay import replay

    if args.domain_id is not None:
        set_domain_id(args.domain_id)
    div, contents, result = replay(args.bag, args.rtol, args.atol, domain_id=args.domain_id)
    out = {"bag": str(args.bag), "states_recorded": len(contents.states), "states_replayed": len(result.states),
           "identical_within_tolerance": div is None, "truncated": bool(contents.recovered),
           "divergence": None if div is None else {"step": div.step, "field": div.field,
                                                  "recorded": jsonable(div.recorded),
                                                  "replayed": jsonable(div.replayed)}}
    if div is None:
        cut = (f" (the bag is truncated: it holds the first {len(contents.states)} of the "
               f"{len(result.states)} replayed)") if contents.recovered else ""
        emit(args, out, f"replay of {args.bag}: {len(contents.states)} states agree "
                         f"(rtol {args.rtol:g}, atol {args.atol:g}){cut}")
        return EXIT_OK
    if args.json:
        print(json.dumps(out, allow_nan=False))
    print(f"tether-capture: replay diverges at {div}", file=sys.stderr)
    return EXIT_FAILED
