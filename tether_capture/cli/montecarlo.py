"""``tether-capture montecarlo``: Monte Carlo dispersions: capture probability and robust tether mass."""
from __future__ import annotations

import signal
from pathlib import Path

from ..core import schema
from ._common import EXIT_OK, emit, fail, StopOnSignal, add_capture_args, checked_hill_fraction

NAME = "montecarlo"
HELP = "Monte Carlo dispersions: capture probability and robust tether mass"


def add_arguments(mo):
    mo.add_argument("dispersions", help="a dispersion file, e.g. config/montecarlo/venus_optimum_realistic.yaml")
    mo.add_argument("--samples", type=int, default=None, help="override the file's sample count (the main study's; a scale study keeps its scale_study.samples per factor)")
    mo.add_argument("--seed", type=int, default=None, help="override the file's seed")
    mog = mo.add_mutually_exclusive_group()
    mog.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    mog.add_argument("--scheduler", default=None, help="a Dask scheduler address")
    mo.add_argument("--out", default=None, help="output directory (default out/montecarlo_<file>)")
    mo.add_argument("--fresh", action="store_true", help="discard finished chunks in --out")
    mo.add_argument("--no-progress", action="store_true")
    mo.add_argument("--json", action="store_true")
    # default None: the dispersion file's rule (bound, the default definition of captured_fraction)
    add_capture_args(mo, default=None,
                     help="the rule of captured_fraction: e2 < 1 (the file's default, bound), e2 < 0.995, "
                          "or bound with apoapsis <= k Hill radii (stable)",
                     rules=schema.CAPTURE_RULES_UNPROPAGATED)

def main(args):
    from dataclasses import replace

    from ..analysis import montecarlo as M
    from ..analysis.search import SearchInterrupted

    study = M.load_study(args.dispersions)
    if args.samples is not None:
        study = replace(study, samples=args.samples)     # in range (cli/_common.py's OPTION_RANGES)
        M.check_cost(study)
    if args.seed is not None:
        study = replace(study, seed=args.seed)
    if args.capture is not None:
        study = replace(study, capture=args.capture)
    if args.hill_fraction is not None:
        study = replace(study, hill_fraction=checked_hill_fraction(args.hill_fraction))
    out = Path(args.out) if args.out else Path("out") / f"montecarlo_{Path(args.dispersions).stem}"
    bar = None if args.no_progress else M.Progress(M.chunk_specs(study))
    stop = StopOnSignal()
    try:
        res = M.run(study, out, scheduler=args.scheduler, workers=args.workers, progress=bar, interrupt=stop,
                    fresh=args.fresh)
    except SearchInterrupted as exc:
        return fail(f"tether-capture: montecarlo stopped: {exc}; run the same command again to resume",
                    128 + (stop.signum or signal.SIGINT), args.json, interrupted=True)
    finally:
        stop.restore()
        if bar:
            bar.close()
    stats = M.statistics(res)
    files = M.write_outputs(res, stats, out)
    stats.update(wall_s=res.wall_s, files=files, out_dir=str(out))
    emit(args, M._clean(stats), M.summary_text(stats, files) + f"\n  {res.wall_s:.1f} s")
    return EXIT_OK
