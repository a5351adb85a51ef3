"""bag_recorder: writes every topic of the suite, /clock included, into a rosbag2 bag.

In the run's process (``at_publisher``, the default) the suite's own publishers hand the
recorder the bytes they publish (ros/raw_tap.py): no DDS delivery to a reader of the
recorder's and no take, which keeps recording cheap for the lockstep suite. Every other topic
(an outside controller's, ``--tension-from``, the markers, /diagnostics), and every topic of
the recorder as its own executable, is taken from raw subscriptions (nothing is decoded); so
are the messages of any other publisher that joins a topic recorded at its publishers (told by
its GID, checked every ``GRAPH_POLL_S``). A timer takes whatever has arrived every
``poll_interval_s``, in one batch. A message's simulation-time stamp is its bag timestamp
(``log_time`` and ``publish_time`` alike, whichever way it was recorded): a bag replays on the
simulation's time line, and a message recorded at its publisher is filed in the order it was
published.

Each topic's channel records the QoS profiles its publishers offered, read from the ROS graph
when the topic's first message is written (as rosbag2 does on discovering a topic); a topic
whose publishers the graph does not show (yet) records the profile the suite's publisher of it
declares (ros/qos.py): so /release_event is recorded transient local and ``ros2 bag play``
republishes it latched.

What a SIGKILL can lose: the messages not yet written to the file, at most
``flush_interval_s`` (1 s) of wall time of the run. SIGINT and SIGTERM close the
bag properly and lose nothing: as its own executable, a signal only marks the recorder
finished (rclpy's handler would raise KeyboardInterrupt wherever the recorder is, between
taking a batch and writing it too); the spin then ends, and the close takes what is left.
"""
from __future__ import annotations

from .. import environment  # noqa: F401
from rclpy.node import Node

from ...bag import BagWriter, qos_profile_dict, zero_padded_cdr
from ..raw_tap import GRAPH_POLL_S, RawTap
from ...core.errors import InputError

FLUSH_INTERVAL_S = 1.0
POLL_INTERVAL_S = 0.005
IDLE_POLLS = 10             # empty polls in a row: then poll every GRAPH_POLL_S until something comes
MATCH_POLL_S = 0.01


class RecorderNode(Node):
    def __init__(self, path, *, scenario_yaml: str, storage: str = "mcap", run_options=None, context=None,
                 flush_interval_s: float = FLUSH_INTERVAL_S, poll_interval_s: float = POLL_INTERVAL_S,
                 name: str = "bag_recorder", announce=None, at_publisher: bool = True):
        super().__init__(name, context=context)
        self._tap = RawTap(name + "_tap", context, at_publisher=at_publisher, rewrite_padding=zero_padded_cdr)
        self.tap_subscriptions = self._tap.subscriptions
        try:
            self.bag = BagWriter(path, storage, scenario_yaml, run_options=run_options,
                                 offered_qos=self.offered_qos)
        except BaseException:
            self._tap.destroy()
            raise
        # one poll timer, every poll_interval_s while messages come and every GRAPH_POLL_S when none
        # have for IDLE_POLLS polls: an idle recorder does not keep the executor busy (the run's end
        # waits for a quiet executor, bringup._drain: a 5 ms timer held it 2 s); the graph is looked
        # at for other publishers every GRAPH_POLL_S either way
        self._periods = (poll_interval_s, max(GRAPH_POLL_S, poll_interval_s))
        self._graph_every = max(1, round(GRAPH_POLL_S / poll_interval_s))
        self._idle, self._empty_polls, self._polls = False, 0, 0
        self._poll_timer = self.create_timer(poll_interval_s, self._kept(self._on_poll_timer))
        self.create_timer(flush_interval_s, self._kept(self.flush))
        # a write that failed (a full disk): kept here for the run to raise as its one error line,
        # not raised inside the executor (which would print its own block around it)
        self.failure = None
        if self._tap.at_publisher:
            self._tap.check_publishers()
        self.stop_signals = None    # as its own executable: its StopSignals
        self.exit_status = 0
        self._announce = announce
        if announce is not None:
            # the handshake of a recorder in its own process (ros/recorder_process.py): the topics it
            # records, then each one whose reader has matched a publisher (nothing it sends is lost)
            self._unmatched = list(self.tap_subscriptions)
            for sub in self._unmatched:
                announce(f"recording {sub.topic_name}")
            announce("listening")
            self._match_timer = self.create_timer(MATCH_POLL_S, self._announce_matches)

    def _kept(self, callback):
        def run():
            try:
                callback()
            except InputError as exc:
                self.failure = exc
                if self.stop_signals is not None:   # as its own executable: its one line, exit 2
                    self.get_logger().error(str(exc))
                    self.exit_status = 2
        return run

    def _announce_matches(self):
        for sub in [s for s in self._unmatched if s.get_publisher_count() > 0]:
            self._unmatched.remove(sub)
            self._announce(f"matched {sub.topic_name}")
        if not self._unmatched:
            self._match_timer.cancel()

    def offered_qos(self, topic: str) -> list:
        """The QoS profiles offered on ``topic`` (as recorded, e.g. /release_event) in rosbag2's
        mappings: those of its publishers in the ROS graph, else the suite's declared one."""
        return [qos_profile_dict(p) for p in self._tap.offered_profiles(topic)]

    def _on_poll_timer(self):
        if self.bag.closed:
            return
        self._polls += 1
        if self._tap.at_publisher and (self._idle or self._polls % self._graph_every == 0):
            self._tap.check_publishers()
        taken = self.poll()
        self._empty_polls = 0 if taken else self._empty_polls + 1
        if self._idle == (self._empty_polls >= IDLE_POLLS):
            return
        self._idle = not self._idle
        self._poll_timer.cancel()
        self.destroy_timer(self._poll_timer)
        self._poll_timer = self.create_timer(self._periods[self._idle], self._on_poll_timer)

    def poll(self) -> int:
        """Take everything that has arrived and write it, in time order; returns the count."""
        if self.bag.closed:
            return 0
        batch = self._tap.take()
        if batch:
            self.bag.write_stamped(batch)
        return len(batch)

    def flush(self):
        """Everything received so far onto the disk."""
        if not self.bag.closed:
            self.poll()
            self.bag.flush()

    @property
    def finished(self) -> bool:
        """A signal asked the executable to stop (run_node then ends the spin and closes it)."""
        return self.failure is not None or (self.stop_signals is not None and self.stop_signals.signum is not None)

    @property
    def counts(self) -> dict:
        return dict(self.bag.counts)

    @property
    def recorded_at_publisher(self) -> list:
        """The topics (recorded names) the suite's own publishers hand over."""
        return sorted(t[1] for t in self._tap.at_publisher.values())

    def close(self):
        if not self.bag.closed:
            self._tap.detach()      # the local publishers hand over nothing more; what they did is taken
            while self.poll():
                pass
            self.bag.close()

    def destroy_node(self):
        self.close()
        self._tap.destroy()
        return super().destroy_node()


ROLE = "bag_recorder"


def _recorder_from_parameters(**kw):
    """The recorder as its own executable: ``bag_path`` (required), ``storage``, ``scenario_file``
    (embedded so that ``tether-capture replay`` can re-run the bag), ``run_options`` (a JSON object
    recorded as how the run was composed), ``announce_matches`` (the handshake lines on stdout that
    ``run --record-process`` waits for, ros/recorder_process.py)."""
    import json

    from rcl_interfaces.msg import ParameterDescriptor

    from ...core import InputError, schema
    from ...scenario import load_scenario
    from ... import bag as bagmod

    probe = Node(ROLE, **kw)
    try:
        path = probe.declare_parameter("bag_path", "", ParameterDescriptor(
            description="the new bag's directory (must not exist)", read_only=True)).value
        storage = probe.declare_parameter("storage", "mcap", ParameterDescriptor(
            description="mcap or sqlite3", additional_constraints="one of mcap, sqlite3", read_only=True)).value
        scenario_file = probe.declare_parameter("scenario_file", "", ParameterDescriptor(
            description="the scenario file embedded in the bag (empty: none)", read_only=True)).value
        options_text = probe.declare_parameter("run_options", "", ParameterDescriptor(
            description="a JSON object: how the run was composed (empty: this executable)", read_only=True)).value
        announce = probe.declare_parameter("announce_matches", False, ParameterDescriptor(
            description="print the topics recorded and each one's first matched publisher on stdout",
            read_only=True)).value
    finally:
        probe.destroy_node()
    if not path:
        raise InputError("bag_path", path, "a path for the new bag")
    if storage not in schema.BAG_STORAGES:
        raise InputError("storage", storage, "one of " + ", ".join(schema.BAG_STORAGES))
    run_options = {"executable": ROLE}
    if options_text:
        try:
            run_options = json.loads(options_text)
        except ValueError:
            run_options = None
        if not isinstance(run_options, dict):
            raise InputError("run_options", options_text, "a JSON object")
    text = bagmod.scenario_yaml_text(load_scenario(scenario_file)) if scenario_file else ""
    bagmod.check_output_location(path, storage)
    signals = StopSignals()     # before the handshake's first line (whoever reads it may stop it at once)
    node = RecorderNode(path, scenario_yaml=text, storage=storage, run_options=run_options,
                        announce=_print_line if announce else None, **kw)
    node.stop_signals = signals
    return node


class StopSignals:
    """SIGINT and SIGTERM only noted (after rclpy.init, whose handlers these replace): the recorder
    is then finished, instead of a KeyboardInterrupt raised wherever it was."""

    def __init__(self):
        import signal
        self.signum = None
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._note)

    def _note(self, signum, _frame):
        self.signum = signum


def _print_line(text: str):
    print(text, flush=True)


def main(args=None):
    from ..executable import run_node
    return run_node(_recorder_from_parameters, args, until_finished=True)


if __name__ == "__main__":
    import sys
    sys.exit(main())
