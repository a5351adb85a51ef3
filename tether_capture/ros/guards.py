"""Guards on the suite's topic inputs: isolation, trusted in-process links, plausible clocks.

- Isolation by default: a self-contained run (its own controller, or a rigid tether) puts every
  node of its context, /clock included, under a namespace of its own
  (``/tether_capture_<pid>_<random>``), so that another suite on the same domain, or anybody
  publishing on ``/tether_state``, ``/tension_command``, ``/release_event``, ``/step_ack`` or
  ``/clock``, cannot reach it. A run that waits for an outside controller (``--no-controller``)
  keeps the plain names, which that controller must find.
- Trusted links: when the release monitor and the controller live in the run's own process,
  their release events, acks and tension commands reach the dynamics node through a direct
  call as well as on the topic; the same inputs arriving on the topic (from anybody else, a
  second tension source, a forged release event) are then rejected and counted, never acted on.
  States given to the release monitor and the controller must be the bytes the dynamics
  node published last (they then take its state object and decode nothing), so a spoofed
  TetherState is dropped (and counted) too.
- /clock: a tick with a negative time, or older than the last one, is ignored and counted.

These are hooks, not a new architecture: each node keeps working on its topics alone when
nothing is wired (an outside controller, a test's scripted node).
"""
from __future__ import annotations

import itertools
import math
import os
import secrets
from collections import deque

from . import environment  # noqa: F401  (before rclpy)
from rclpy.serialization import deserialize_message

NAMESPACE_PREFIX = "tether_capture_"
_counter = itertools.count()


def run_namespace() -> str:
    """A namespace nobody else uses: the process, a counter and a random part."""
    return f"/{NAMESPACE_PREFIX}{os.getpid()}_{next(_counter)}_{secrets.token_hex(3)}"


def context_args(namespace: str | None) -> list | None:
    """rclpy.init arguments that put every node of the context, and /clock, under ``namespace``."""
    if not namespace:
        return None
    ns = "/" + namespace.strip("/")
    return ["--ros-args", "-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"]


class ClockGuard:
    """Accepts /clock ticks that are finite, not negative and not older than the last one."""

    def __init__(self):
        self.last_ns = -1
        self.rejected = 0

    def accept(self, clock_msg) -> bool:
        return self.accept_stamp(clock_msg.clock.sec, clock_msg.clock.nanosec)

    def accept_stamp(self, sec: int, nanosec: int) -> bool:
        t = sec * 1_000_000_000 + nanosec
        if sec < 0 or t < self.last_ns:
            self.rejected += 1
            return False
        self.last_ns = t
        return True


class TrustedInputs:
    """Which of the dynamics node's inputs come through a direct in-process link.

    A wired node calls the dynamics node directly (``deliver``) and also publishes on the topic
    for everybody else (the recorder, observers); each direct delivery expects its own copy back
    from the topic, which is dropped silently: recognised by its bytes when the delivery gave
    them (a raw subscription then decodes nothing of its own), else by a count. Any other
    message of a wired kind on the topic is someone else's: counted (``foreign_messages`` and
    the state's ``rejected_commands``) and never acted on. Before the start and after the end
    messages go to the handler as before (it counts them as ignored).
    """

    OWN_BYTES_KEPT = 64     # own copies awaited by their bytes (a copy never seen cannot grow it)

    def __init__(self, node):
        self.node = node
        self.wired: set = set()
        self.own_copies: dict = {}
        self.own_bytes: dict = {}
        self.foreign_messages = 0

    def deliver(self, kind: str, handler):
        def direct(msg, raw: bytes | None = None):
            if raw is None:
                self.own_copies[kind] = self.own_copies.get(kind, 0) + 1
            else:
                self.own_bytes.setdefault(kind, deque(maxlen=self.OWN_BYTES_KEPT)).append(raw)
            handler(msg)
        return direct

    def wrap(self, kind: str, handler, selector=None, msgtype=None):
        """The topic callback of ``kind``; with ``msgtype`` it takes raw bytes (raw=True)."""
        def on_topic(msg):
            if msgtype is not None:
                own = self.own_bytes.get(kind)
                if own and msg == own[0]:
                    own.popleft()                   # our own message, already acted on
                    return
                try:
                    msg = deserialize_message(msg, msgtype)
                except Exception:                   # not a message of its type: nobody's answer
                    self._foreign()
                    return
            if kind in self.wired and (selector is None or selector(msg)):
                if self.own_copies.get(kind, 0) > 0:
                    self.own_copies[kind] -= 1      # our own message, already acted on
                    return
                if self._foreign():
                    return
            handler(msg)
        return on_topic

    def _foreign(self) -> bool:
        n = self.node
        if n.started and not n.finished:
            self.foreign_messages += 1
            n.stepper.reject()
            return True
        return False


def own_state_of(dynamics):
    """``f(raw)``: the dynamics node's last state (its core StepState) when ``raw`` is the bytes it
    published for it, else None (spoofed, or a state the dynamics node has moved past)."""
    def own_state(raw):
        mine = dynamics._state_bytes
        if mine is None:
            return None
        if raw == mine or (raw[:len(mine)] == mine and len(raw) - len(mine) < 4 and not any(raw[len(mine):])):
            return dynamics.last_state          # (a transport may pad to a multiple of 4 bytes)
        return None
    return own_state


def wire(dynamics, release=None, controller=None):
    """Connect the in-process release monitor and controller to the dynamics node directly."""
    own_state = own_state_of(dynamics)
    t = dynamics.trusted
    if release is not None and release.participant in dynamics.participants:
        dynamics.wired_release = release.participant
        release.direct_release = t.deliver("release", dynamics._on_release)
        release.direct_ack = t.deliver("release_ack", dynamics._on_ack)
        release.own_state = own_state
        t.wired.update({"release", "release_ack"})
    if controller is not None:
        controller.direct_command = t.deliver("tension", dynamics._on_tension)
        controller.own_state = own_state
        t.wired.add("tension")


def finite_or_none(x):
    return x if isinstance(x, float) and math.isfinite(x) else None
