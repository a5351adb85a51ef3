"""``tether-capture bag``: inspect, plot, export or play back a recorded bag."""
from __future__ import annotations

from pathlib import Path

from ._common import EXIT_OK, Parser, StopOnSignal, emit, orbit_lines

NAME = "bag"
HELP = "inspect, plot, export or play back a recorded bag"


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
    bpl = bsub.add_parser("play", help="publish the recorded messages on their topics, with their recorded QoS",
                          description="Publish every recorded message (as recorded, in order) on its topic with "
                                      "the QoS recorded for it, at the recorded pace over --rate "
                                      "(docs/interfaces.md, \"Playing a bag back\").")
    bpl.add_argument("bag")
    bpl.add_argument("--rate", type=float, default=1.0, metavar="X",
                     help="X times the recorded pace (the recorded times are simulation seconds), (0, 1e9]")
    bpl.add_argument("--loop", action="store_true", help="play again from the start until stopped (Ctrl-C)")
    bpl.add_argument("--topics", nargs="+", default=None, metavar="TOPIC", help="only these recorded topics")
    bpl.add_argument("--clock", action="store_true",
                     help="publish /clock from the player (each message's recorded time) instead of the recorded one")
    bpl.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                     help="before the first message, wait until every played topic has N subscriptions [0, 1000]")
    bpl.add_argument("--wait-s", type=float, default=60.0, metavar="S",
                     help="the longest --wait-subscribers waits, s [0, 3600] (default 60)")
    bpl.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID to play on")
    bpl.add_argument("--json", action="store_true")


def _play(args):
    from ._common import set_domain_id
    from ..bag.reader import raw_messages
    if args.domain_id is not None:
        set_domain_id(args.domain_id)
    info, messages = raw_messages(args.bag, args.topics)
    import rclpy

    from ..ros.bag_player import BagPlayer
    stop = StopOnSignal()
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    player = BagPlayer(info, clock=args.clock, context=context)
    try:
        matched = player.wait_for_subscribers(args.wait_subscribers, args.wait_s, stop)
        out = player.play(messages, rate=args.rate, loop=args.loop, stop=stop)
    finally:
        stop.restore()
        player.destroy_node()
        rclpy.shutdown(context=context)
    obj = {"bag": str(args.bag), "messages": out.messages, "loops": out.loops, "counts": out.counts,
           "rate": args.rate, "wall_s": out.wall_s, "max_late_s": out.max_late_s,
           "start_monotonic_s": out.start_monotonic_s, "stopped": out.stopped,
           "subscribers_matched": matched}
    emit(args, obj, f"played {out.messages} messages on {len(out.counts)} topics in {out.wall_s:.2f} s "
                    f"(rate {args.rate:g}, {out.loops} complete pass{'es' if out.loops != 1 else ''})"
                    + ("" if matched else f"; not every topic had {args.wait_subscribers} subscriptions"))
    return 128 + stop.signum if stop.signum else EXIT_OK


def main(args):
    from .. import bag as bagmod

    if args.bag_command == "play":
        return _play(args)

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
