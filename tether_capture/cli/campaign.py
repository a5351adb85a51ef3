"""``tether-capture campaign``: controllers flown through the node suite over the Monte Carlo's
dispersions and faults: scorecards, the paired comparison, bags of the worst samples."""
from __future__ import annotations

from pathlib import Path

from ._common import EXIT_OK, emit, with_search_errors

NAME = "campaign"
HELP = "controllers through the node suite over dispersions and faults: scorecards, paired differences"


def add_arguments(ap):
    ap.add_argument("campaign", help="a campaign file, e.g. config/campaigns/table4_case1.yaml")
    ap.add_argument("--samples", type=int, default=None, help="override the file's sample count")
    ap.add_argument("--seed", type=int, default=None, help="override the file's seed")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None,
                   help="local processes, each flying its samples' suites under namespaces of their own (default 1)")
    g.add_argument("--scheduler", default=None, help="a Dask scheduler address (each worker runs its suites locally)")
    ap.add_argument("--out", default=None, help="output directory (default out/campaign_<file>)")
    ap.add_argument("--fresh", action="store_true", help="discard finished chunks in --out")
    ap.add_argument("--bags", type=int, default=None,
                    help="the worst samples of each controller kept as bags (default: the file's, 2); 0: none")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--json", action="store_true")


def main(args):
    from dataclasses import replace

    from ..analysis import campaign as C
    from ..analysis.campaign.plan import with_samples
    from ..analysis.montecarlo import Progress

    camp = with_samples(C.load_campaign(args.campaign), args.samples, args.seed)
    if args.bags is not None:
        camp = replace(camp, bags=args.bags, max_bags=max(camp.max_bags, args.bags) if args.bags else 0)
    out = Path(args.out) if args.out else Path("out") / f"campaign_{Path(args.campaign).stem}"
    bar = None if args.no_progress else Progress(C.chunk_specs(camp), label="campaign")
    try:
        res = with_search_errors(lambda stop: C.run(camp, out, scheduler=args.scheduler, workers=args.workers,
                                                    progress=bar, interrupt=stop, fresh=args.fresh), args)
    finally:
        if bar:
            bar.close()
    if res is None:        # stopped: the finished chunks are kept, a rerun resumes
        return args.interrupted_status
    cards = C.scorecards(res)
    pair = C.paired(res)
    bags = C.keep_bags(res, out) if camp.max_bags > 0 else []
    files = C.write_outputs(res, cards, pair, out, bags, with_figures=not args.no_figures)
    obj = {"campaign": str(args.campaign), "samples": camp.study.samples, "seed": camp.study.seed,
           "wall_s": res.wall_s, "scorecards": cards, "paired": pair, "bags": bags, "files": files,
           "out_dir": str(out)}
    from ..analysis.montecarlo import _clean
    emit(args, _clean(obj), C.summary_text(cards, pair, files) + f"\n  {res.wall_s:.1f} s")
    return EXIT_OK

