"""``tether-capture run``: a scenario through the ROS 2 node suite, in one process."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..core import schema
from ._common import EXIT_OK, EXIT_FAILED, EXIT_NOT_STARTED, emit, StopOnSignal, hill_fields, hill_text, orbit_lines

NAME = "run"
HELP = "a scenario through the ROS 2 node suite, in one process"


def add_arguments(r):
    r.add_argument("scenario", help="a scenario file (ROS params YAML), e.g. config/scenarios/table3_venus.yaml")
    r.add_argument("--no-controller", action="store_true", help="leave tension_command to an outside node")
    r.add_argument("--mode", choices=schema.MODES, default=None, help="override the scenario's mode")
    r.add_argument("--step-s", type=float, default=None, help="override the scenario's step")
    r.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID for this run")
    r.add_argument("--record", default=None, metavar="BAG", help="record every topic to a new rosbag2 bag")
    r.add_argument("--storage", choices=schema.BAG_STORAGES, default=schema.BAG_STORAGES[0], help="bag storage (default mcap)")
    r.add_argument("--tension-from", default=None, metavar="BAG",
                   help="open loop: play a recorded bag's tension_command stream instead of the controller")
    r.add_argument("--length-from", default=None, metavar="BAG",
                   help="open loop: play a recorded bag's length_command stream instead of the profile")
    r.add_argument("--namespace", default=None, metavar="NS",
                   help="run the nodes in namespace NS, their relative topics and the clock with it: "
                        "-r __ns:=NS -r /clock:=NS/clock")
    r.add_argument("--foxglove", type=int, nargs="?", const=8765, default=None, metavar="PORT",
                   help="live view: serve every topic and markers to the Foxglove app on ws://127.0.0.1:PORT "
                        "(default 8765; needs foxglove-sdk)")
    r.add_argument("--foxglove-wait", action="store_true",
                   help="with --foxglove: start only once a client has subscribed to tether_state")
    r.add_argument("--paused", action="store_true",
                   help="start paused after step 0 and wait for simulation-control calls "
                        "(<node>/step_simulation, set_simulation_state, ...: docs/interfaces.md)")
    r.add_argument("--real-time-factor", type=float, default=None, metavar="X",
                   help="free run at X simulated seconds per wall second (-p mode:=free_run -p real_time_factor:=X)")
    r.add_argument("--no-progress", action="store_true")
    r.add_argument("--json", action="store_true")
    r.epilog = ("Anything after --ros-args goes to every node: -p name:=value, --params-file F, -r remaps "
                "(-r release_monitor:__node:=cutter renames one node). The scenario file is each node's "
                "params file; ROS arguments win over it.")


def main(args):
    from ..core import errors
    from ..scenario import load_scenario

    scen = load_scenario(args.scenario)
    # the nodes read the scenario file itself (node-keyed blocks included), then these
    ros_args = []
    if args.mode is not None:
        scen = scen.with_values(mode=args.mode)
        ros_args += ["-p", f"mode:={args.mode}"]
    if args.real_time_factor is not None:
        if args.mode == "lockstep":
            raise errors.InputError("real_time_factor", args.real_time_factor,
                                    "free run only (it sets mode free_run): drop --mode lockstep")
        scen = scen.with_values(mode="free_run", real_time_factor=args.real_time_factor)
        ros_args += ["-p", "mode:=free_run", "-p", f"real_time_factor:={float(args.real_time_factor)!r}"]
    if args.step_s is not None:
        scen = scen.with_values(step_s=args.step_s)
        ros_args += ["-p", f"step_s:={float(args.step_s)!r}"]
    if args.namespace is not None:
        # the suite's own clock with it: a namespaced run follows its own time line, not another's
        ns = _namespace_arg(args.namespace)
        ros_args += ["-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"]
    ros_args += [a for a in getattr(args, "ros_args", []) if a != "--ros-args"]
    scen = _with_ros_param_overrides(scen, ros_args)   # what the bag embeds, the bar counts
    from .. import bag as bagmod
    from ..scenario import make_stepper

    extra, length_node, builtin = [], None, not args.no_controller
    if args.tension_from or args.length_from:
        if not scen["controller"]:
            raise errors.InputError("tension_from/length_from", args.tension_from or args.length_from,
                                    "a scenario with controller: true")
    if args.tension_from:
        rec = bagmod.read_bag(args.tension_from)
        commands = {m.step: (m.tension, m.saturated, m.unsaturated_tension)
                    for _, m in rec.messages.get("/tension_command", [])}
        if not commands:
            raise errors.InputError("tension_from", args.tension_from, "a bag with tension_command messages")
        builtin = False
    if args.length_from:
        rec = bagmod.read_bag(args.length_from)
        lengths = {m.step: m.length for _, m in rec.messages.get("/length_command", [])}
        if not lengths:
            raise errors.InputError("length_from", args.length_from, "a bag with length_command messages")
    if args.record:
        n_steps = make_stepper(scen).n_steps
        bagmod.check_output_location(args.record, args.storage,
                                     bagmod.expected_bag_bytes(n_steps, scen["controller"]))
    from ..ros.bringup import run_suite, summary_dict

    if args.tension_from:
        from ..ros.nodes.playback import TensionPlaybackNode
        extra.append(lambda ctx: TensionPlaybackNode(commands, sensor=scen["sensor"], context=ctx))
    if args.length_from:
        from ..ros.nodes.playback import LengthPlaybackNode
        length_node = lambda ctx: LengthPlaybackNode(scen, lengths, context=ctx)  # noqa: E731
    if args.record:
        from ..ros.nodes.recorder import RecorderNode
        run_options = {"builtin_controller": builtin and not args.no_controller,
                       "tension_from": args.tension_from, "length_from": args.length_from}
        extra.append(lambda ctx: RecorderNode(args.record, scenario_yaml=bagmod.scenario_yaml_text(scen),
                                              storage=args.storage, run_options=run_options, context=ctx))
    bridges = []
    if args.foxglove is not None or args.foxglove_wait:
        extra += _live_view(scen, args, lambda: bool(stop()), bridges)
    stop = StopOnSignal()
    bar = _progress_bar(scen, args)

    where = {}

    def on_ready(dynamics):
        where.update(namespace=dynamics.get_namespace(), clock_topic=dynamics.clock_pub.topic_name,
                     simulation_control_node=dynamics.get_fully_qualified_name())
        if not args.json:       # with --json the object says it (stderr stays for one error line)
            print(f"tether-capture: run in namespace {where['namespace']}, clock {where['clock_topic']}, "
                  f"simulation control {where['simulation_control_node']}/*", file=sys.stderr, flush=True)
        if bar:
            bar.set_total(dynamics)
    try:
        result = run_suite(scen, params_file=args.scenario, ros_args=ros_args, builtin_controller=builtin,
                           domain_id=args.domain_id, progress=bar.update_state if bar else None,
                           extra_nodes=extra, length_node=length_node, interrupt=stop,
                           on_ready=on_ready, sim_control=True,
                           start_state="paused" if args.paused else "playing")
    finally:
        stop.restore()
        if bar:
            bar.close()
    out = summary_dict(result)
    out["scenario"] = str(args.scenario)
    out.update(where)
    if out["release"] is not None:
        out["release"]["payload"].update(hill_fields(scen["planet"], out["release"]["payload"]["apoapsis_m"]))
    if args.record:
        out["bag"] = str(args.record)
    if bridges:
        out["foxglove"] = {"url": bridges[0].url, "forwarded": dict(bridges[0].forwarded)}
    if stop.signum is not None:
        out["interrupted"] = True
        msg = (f"tether-capture: stopped by signal {stop.signum} at step {result.steps}"
               + (f"; the bag {args.record} is closed and readable" if args.record else ""))
        if args.json:             # the run's summary so far, with the keys every interrupted command has
            out.update(error=msg, exit_status=128 + stop.signum)
            print(json.dumps(out, allow_nan=False))
        print(msg, file=sys.stderr)
        return 128 + stop.signum
    if result.start_failed:
        msg = ("tether-capture: run did not start (FAULT_START_TIMEOUT): a participant did not appear within "
               "start_timeout_s (is the outside controller running? see the log line above)")
        emit(args, out, msg)
        return EXIT_NOT_STARTED
    lines = [f"{Path(args.scenario).name}: {result.steps} steps in {result.wall_s:.2f} s "
             f"({out['steps_per_s']:.0f} steps/s, {scen['mode']})"
             + (f", after {result.start_wait_s:.1f} s waiting for the participants" if result.start_wait_s >= 0.1 else "")]
    rel = out["release"]
    if rel is not None:
        lines.append(f"  release at step {rel['step']}, t = {rel['time_s']:.1f} s, f = {rel['true_anomaly_deg']:.3f} deg, "
                     f"tension {rel['tension_cm_n']:.1f} N")
        lines += orbit_lines(rel, "  ")
        lines.append("  " + hill_text(rel["payload"]))
    else:
        lines.append("  no release: the payload's eccentricity never met the release policy")
    if result.fault:
        lines.append(f"  FAULT: {result.fault_name}")
    if out.get("free_run"):
        lines.append("  " + free_run_text(out["free_run"]))
    # what the verdict covers, said with it: the two-body margin at the release, not the Sun's tide
    lines.append(f"  CAPTURED: e2 < {scen['capture_eccentricity']:g} at the release (two-body; the Sun is not judged: "
                 "tether-capture threebody)" if result.captured else f"  NOT captured ({result.verdict})")
    emit(args, out, "\n".join(lines))
    return EXIT_OK if result.captured else EXIT_FAILED


def _live_view(scen, args, stop, bridges):
    """The extra nodes of ``--foxglove``: refused before the run if foxglove-sdk is missing."""
    from ..core import errors
    from ..ros import foxglove_bridge

    if args.foxglove is None:
        raise errors.InputError("foxglove_wait", True, "used with --foxglove [PORT]")
    foxglove_bridge.require_foxglove()

    def ready(bridge):
        bridges.append(bridge)
        print(f"tether-capture: live view on {bridge.url} (Foxglove: Open connection)"
              + ("; waiting for a client" if args.foxglove_wait else ""), file=sys.stderr, flush=True)
    return foxglove_bridge.live_view_nodes(scen, args.foxglove, wait_for_client=args.foxglove_wait, stop=stop,
                                           on_ready=ready)


def free_run_text(fr: dict) -> str:
    """One line of the free run's timing account (ros/sim_control/free_run.py)."""
    ach = fr["achieved_real_time_factor"]
    return (f"free run: real-time factor {ach:.4g} of {fr['target_real_time_factor']:g}" if ach is not None
            else f"free run at {fr['target_real_time_factor']:g}: no step measured") + \
        (f"; {fr['deadline_misses']} deadline misses, {fr['late_steps']} late steps of {fr['measured_steps']}"
         f" (worst {1e3 * fr['max_lateness_s']:.2f} ms late, period {1e3 * fr['step_period_s']:.3g} ms)")


def _namespace_arg(ns: str) -> str:
    """A ROS namespace as given to --namespace: absolute, REP-144 tokens."""
    import re
    from ..core import errors
    if not re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", ns or ""):
        raise errors.InputError("namespace", ns, "an absolute ROS namespace such as /sim1 (letters, digits, _)")
    return ns


def _with_ros_param_overrides(scen, ros_args):
    """``scen`` with the global ``-p name:=value`` of ``ros_args`` applied (the nodes get them too)."""
    from ..data import parse_yaml
    from ..scenario import SCHEMA
    changes = {}
    for flag, item in zip(ros_args, ros_args[1:]):
        if flag in ("-p", "--param") and ":=" in item:
            name, _, text = item.partition(":=")
            if name in SCHEMA:
                changes[name] = parse_yaml(text, name)
    return scen.with_values(**changes) if changes else scen


class _Bar:
    """The run's step bar. It appears at the first published state, so that its rate and ETA count the
    stepping, not the nodes' start-up and discovery (drawn from the start, it printed 0 % twice and
    ended at a quarter of the summary's step rate)."""

    def __init__(self, total):
        self.total = total
        self.bar = None
        self.last = 0

    def set_total(self, dynamics):
        """The step count the running dynamics node will take (ROS arguments may change it); called
        before the first spin, so before the bar is drawn."""
        self.total = dynamics.stepper.n_steps

    def update_state(self, s):
        if self.bar is None:
            from tqdm import tqdm
            self.bar = tqdm(total=self.total, unit="step", file=sys.stderr, mininterval=0.5, dynamic_ncols=True)
            self.last = s.step
            self.bar.update(s.step)
        elif s.step - self.last >= 200 or s.finished:
            self.bar.update(s.step - self.last)
            self.last = s.step
        if s.finished:   # closed now: its time is the stepping's, not the nodes' shutdown as well
            self.bar.close()

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _progress_bar(scen, args):
    if args.no_progress:
        return None
    from ..scenario import make_stepper
    return _Bar(make_stepper(scen).n_steps)
