"""The recorder in its own process (``tether-capture run --record BAG --record-process``).

As ``ros2 bag record`` does, the bag_recorder executable (ros/nodes/recorder.py) takes and writes
in a process of its own; the suite's process pays only the DDS delivery inside ``publish``.
Nothing is lost at either end:
- start: the recorder is started first with ``announce_matches``; it prints the topics it records
  and, for each, when its reader has matched a publisher. Before step 0 (``ready``) the suite waits
  until, on every recorded topic its nodes publish, the recorder's reader has matched and the
  suite's writer has matched every reader the graph shows (the recorder's among them): a reliable
  writer then keeps each message until the recorder has acknowledged it;
- end: ``finish`` waits until the recorder has acknowledged every message of the suite's writers
  (before they are destroyed), then ``stop`` sends SIGINT: the recorder takes what is left, closes
  the bag and exits 0. The recorder is in a session of its own (a Ctrl-C at the terminal reaches
  the run, which stops it in that order) and gets SIGTERM if the run dies (PR_SET_PDEATHSIG):
  its bag is closed either way.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import yaml

from . import environment
from . import guards

TAP_NODE = "bag_recorder_tap"
READY_TIMEOUT_S = 30.0
ACK_TIMEOUT_S = 10.0
STOP_TIMEOUT_S = 20.0


class RecorderProcessError(RuntimeError):
    """The recorder process did not come up (it exited, or did not match in time)."""


def _die_with_parent():
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except OSError:
        pass


class RecorderProcess:
    """The bag_recorder executable recording ``scen``'s run under ``namespace`` into ``path``."""

    def __init__(self, path, *, scenario, namespace: str | None, storage: str = "mcap", run_options=None,
                 domain_id: int | None = None, ready_timeout_s: float = READY_TIMEOUT_S):
        environment.prepare(domain_id=domain_id)
        self.path = str(path)
        self.ready_timeout_s = ready_timeout_s
        self.recording, self.matched = set(), set()
        self.listening = False                  # its "listening" line came
        self.heard = threading.Event()          # that line came, or the process's output ended
        self.exit_status = None
        self._files = []
        scen_file = self._temp_yaml(scenario.as_params_file(), "scenario_")
        params = {"/**/bag_recorder": {"ros__parameters": {
            "bag_path": self.path, "storage": storage, "scenario_file": scen_file,
            "run_options": json.dumps(run_options or {}), "announce_matches": True}}}
        cmd = [sys.executable, "-m", "tether_capture.ros.nodes.recorder", "--ros-args",
               "--params-file", self._temp_yaml(params, "recorder_")]
        cmd += (guards.context_args(namespace) or ["--ros-args"])[1:]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
                                     start_new_session=True, preexec_fn=_die_with_parent)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _temp_yaml(self, data, prefix) -> str:
        f = tempfile.NamedTemporaryFile("w", suffix=".yaml", prefix="tether_capture_" + prefix, delete=False)
        with f:
            yaml.safe_dump(data, f, sort_keys=False)
        self._files.append(f.name)
        return f.name

    def _read(self):
        for line in self.proc.stdout:
            word, _, topic = line.strip().partition(" ")
            if word == "recording":
                self.recording.add(topic)
            elif word == "matched":
                self.matched.add(topic)
            elif word == "listening":
                self.listening = True
                self.heard.set()
        self.heard.set()    # the process ended: nobody waits for a line that never comes

    @staticmethod
    def _writers(nodes, topics):
        return [(n, p) for n in nodes for p in list(n.publishers) if p.topic_name in topics]

    def ready(self, nodes):
        """Block until the recorder's readers and the suite's writers (of ``nodes``) have matched
        on every recorded topic those nodes publish; RecorderProcessError if not in time."""
        t_end = time.monotonic() + self.ready_timeout_s
        self.heard.wait(self.ready_timeout_s)
        while True:
            if self.heard.is_set() and not self.listening or self.proc.poll() is not None:
                try:
                    status = self.proc.wait(STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    status = "none (it closed its output)"
                raise RecorderProcessError(f"the recorder process exited with status {status} "
                                           "before the run started (see its log line above)")
            missing = []
            for node, pub in self._writers(nodes, self.recording):
                topic = pub.topic_name
                readers = node.get_subscriptions_info_by_topic(topic)
                if topic not in self.matched or not any(r.node_name == TAP_NODE for r in readers) \
                        or pub.get_subscription_count() < len(readers):
                    missing.append(topic)
            if self.listening and not missing:
                return
            if time.monotonic() > t_end:
                raise RecorderProcessError(f"the recorder process did not match {sorted(set(missing))} within "
                                           f"{self.ready_timeout_s:g} s")
            time.sleep(0.01)

    def finish(self, nodes):
        """Wait until the recorder has acknowledged every message the suite's writers sent."""
        from rclpy.duration import Duration
        if self.proc.poll() is not None:
            return
        for _node, pub in self._writers(nodes, self.recording):
            pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))

    def stop(self) -> int:
        """SIGINT, then the recorder's exit status (0: the bag is closed); kills it if it hangs."""
        try:
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGINT)
            try:
                self.exit_status = self.proc.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.exit_status = self.proc.wait()
            self._reader.join(1.0)
        finally:
            for name in self._files:
                try:
                    os.unlink(name)
                except OSError:
                    pass
            self._files = []
        return self.exit_status
