"""``tether-capture bag``: inspect, plot or export a recorded bag."""
from __future__ import annotations

from pathlib import Path

from ._common import EXIT_OK, Parser, emit, orbit_lines

NAME = "bag"
HELP = "inspect, plot or export a recorded bag"


def add_arguments(b):
    bsub = b.add_subparsers(dest="bag_command", required=True, parser_class=Parser)
    bi = bsub.add_parser("info", help="topics, counts, duration, release and orbits")
    bi.add_argument("bag")
    bi.add_argument("--json", action="store_true")
    bp = bsub.add_parser("plot", help="PNG figures like the paper's Figs. 10, 11, 15-18")
    bp.add_argument("bag")
    bp.add_argument("--out", default=None, help="directory for the figures (default: BAG_plots)")
    bp.add_argument("--json", action="store_true")
    be = bsub.add_parser("export", help="CSV files of the recorded topics")
    be.add_argument("bag")
    be.add_argument("--csv", action="store_true", required=True)
    be.add_argument("--out", default=None, help="directory (default: BAG_csv)")
    be.add_argument("--json", action="store_true")


def main(args):
    from .. import bag as bagmod

    if args.bag_command == "info":
        out = bagmod.info(args.bag)
        lines = [f"{out['bag']}: {out['steps']} states over {out['duration_s']:.1f} s of simulation time "
                 f"(tether_capture {out['version'] or 'unknown'})"]
        for t, n in out["topics"].items():
            lines.append(f"  {t:28s} {n:8d}")
        rel = out["release"]
        if rel:
            lines.append(f"  release at step {rel['step']}, f = {rel['true_anomaly_deg']:.3f} deg ({rel['reason']}), "
                         f"tension {rel['tension_cm_n']:.1f} N")
            lines += orbit_lines(rel, "    ")
        else:
            lines.append("  no release")
        lines.append("  captured" if out["captured"] else "  not captured")
        emit(args, out, "\n".join(lines))
        return EXIT_OK
    if args.bag_command == "plot":
        from ..analysis.bag_figures import plot_bag
        out_dir = Path(args.out) if args.out else Path(str(Path(args.bag)).rstrip("/") + "_plots")
        files = plot_bag(args.bag, out_dir)
        emit(args, {"figures": files}, "\n".join(f"wrote {f}" for f in files))
        return EXIT_OK
    out_dir = Path(args.out) if args.out else Path(str(Path(args.bag)).rstrip("/") + "_csv")
    files = bagmod.export_csv(args.bag, out_dir)
    emit(args, {"files": files}, "\n".join(f"wrote {f}" for f in files))
    return EXIT_OK
