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
  node published last (they then take its state object, ``DynamicsNode.state_of``, and decode
  nothing), so a spoofed TetherState is dropped (and counted) too. The nodes are linked through
  their public ``use_direct_link`` (``wire``).
- /clock: a tick with a negative time, or older than the last one, is ignored and counted; a
  node that knows the flyby's time line also refuses (and counts) a tick beyond the flyby's end
  or more than one step after the last (ClockGuard).
- A second tension source where the topic is the only link (an outside controller,
  ``--no-controller``, or a bag played back): ``SourcePin`` reads each command's publisher GID
  and pins the one source the dynamics node found at the start (or the first to send one);
  commands from any other publisher are rejected and counted, never acted on. rclpy's
  EventsExecutor cannot hand a callback its message info (SystemError) and rclpy's message
  info has no GID, so the command is taken a second time, with its rmw message info, from a
  subscription of a helper node that no executor spins (rcl_take_serialized_message).

These are hooks, not a new architecture: each node keeps working on its topics alone when
nothing is wired (an outside controller, a test's scripted node).
"""
from __future__ import annotations

import itertools
import os
import secrets
import time
from collections import deque

from .wire import decode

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
    """Accepts /clock ticks that are finite, not negative and not older than the last one, or
    back at zero (the start of the flyby again: a ResetSimulation).

    With the suite's time line (``step_s``, ``end_s``: a node that knows the flyby) a tick must
    also lie within the flyby and at most one step after the last one accepted: a tick from the
    future (100000 s into a 3-hour flyby, or a few steps ahead) is rejected and counted, and does
    not make the suite's own next tick look old. Ticks lost by a busy reader (a jump of more than
    a step) are taken up again once a second tick continues the jump by one step, which one
    stray tick never does."""

    SLACK_NS = 1000      # stamps are rounded to the nanosecond: consecutive ticks a step apart +- 1 us

    def __init__(self, step_s: float | None = None, end_s: float | None = None):
        self.last_ns = -1
        self.rejected = 0
        self.step_ns = None if step_s is None else int(round(step_s * 1e9))
        self.end_ns = None if end_s is None else int(round(end_s * 1e9))
        self._ahead = None           # the last tick rejected as a jump ahead

    def accept(self, clock_msg) -> bool:
        return self.accept_stamp(clock_msg.clock.sec, clock_msg.clock.nanosec)

    def accept_stamp(self, sec: int, nanosec: int) -> bool:
        t = sec * 1_000_000_000 + nanosec
        if sec < 0 or (t < self.last_ns and t != 0) or (self.end_ns is not None and t > self.end_ns + self.SLACK_NS):
            self.rejected += 1
            return False
        if self.step_ns is not None and self.last_ns >= 0 and t > self.last_ns + self.step_ns + self.SLACK_NS:
            resumed = self._ahead is not None and abs(t - self._ahead - self.step_ns) <= self.SLACK_NS
            self._ahead = t
            if not resumed:
                self.rejected += 1
                return False
        self._ahead = None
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

    def wrap(self, kind: str, handler, selector=None, msgtype=None, read=None):
        """The topic callback of ``kind``; with ``msgtype`` it takes raw bytes (raw=True), read by
        ``read(bytes)`` when given (ros/wire.py: the fields the handler needs, None for bytes it
        does not know, which are decoded)."""
        def on_topic(msg):
            if msgtype is not None:
                own = self.own_bytes.get(kind)
                if own and msg == own[0]:
                    own.popleft()                   # our own message, already acted on
                    return
                fields = read(msg) if read is not None else None
                msg = fields if fields is not None else decode(msg, msgtype)
                if msg is None:                     # not a message of its type: nobody's answer
                    self.count_foreign()
                    return
            if kind in self.wired and (selector is None or selector(msg)):
                if self.own_copies.get(kind, 0) > 0:
                    self.own_copies[kind] -= 1      # our own message, already acted on
                    return
                if self.count_foreign():
                    return
            handler(msg)
        return on_topic

    def count_foreign(self) -> bool:
        """Someone else's message during the run: counted, and True (not acted on)."""
        n = self.node
        if n.started and not n.finished:
            self.foreign_messages += 1
            n.stepper.reject()
            return True
        return False


def received_state(node, data: bytes, msgtype, own_state):
    """What a raw state subscription of ``node`` received: ``(message, None)`` decoded from the
    bytes when there is no in-process link (``own_state`` None), else ``(None, state)``, the
    dynamics node's own StepState (``own_state(data)``); None when it is neither (not a message
    of ``msgtype``, or not the dynamics node's state: spoofed), counted in ``node.rejected_states``."""
    if own_state is None:
        msg = decode(data, msgtype)
        if msg is not None:
            return msg, None
    else:
        state = own_state(data)
        if state is not None:
            return None, state
    node.rejected_states += 1
    return None


def wire(dynamics, release=None, controller=None):
    """Connect the in-process release monitor and controller to the dynamics node directly, through
    the nodes' public links: each takes the dynamics node's own states (``DynamicsNode.state_of``)
    and hands its answers to the dynamics node's inputs (``take_release``, ``take_ack``,
    ``take_tension``) as well as to the topic."""
    t = dynamics.trusted
    if release is not None and release.participant in dynamics.participants:
        dynamics.wired_release = release.participant
        release.use_direct_link(dynamics.state_of, release=t.deliver("release", dynamics.take_release),
                                ack=t.deliver("release_ack", dynamics.take_ack))
        t.wired.update({"release", "release_ack"})
    if controller is not None:
        if dynamics.tension_pin is not None:
            dynamics.tension_pin.close()     # the direct link decides who the controller is
        controller.use_direct_link(lambda raw: dynamics.state_of(raw, settled_too=True),
                                   tension=t.deliver("tension", dynamics.take_tension))
        t.wired.add("tension")


def loaded_library(name: str):
    """The ctypes handle of the shared library ``name`` (``librcl.so``) that this process has loaded,
    else the venv's. rclpy finds rcl and rmw through LD_LIBRARY_PATH, which may name another ROS
    install (a sourced /opt/ros, another venv) before this one: a second copy of rmw refuses the
    first copy's publishers ("does not match rmw implementation")."""
    import ctypes
    import sys
    try:
        return ctypes.CDLL(name, mode=os.RTLD_NOLOAD)
    except OSError:
        return ctypes.CDLL(os.path.join(sys.prefix, "lib", name))


class _RclTake:
    """rcl_take_serialized_message through ctypes: the bytes and the publisher GID of a message."""

    def __init__(self):
        import ctypes
        self.ct = ctypes
        rcl = loaded_library("librcl.so")
        rcu = loaded_library("librcutils.so")

        class Allocator(ctypes.Structure):
            _fields_ = [(n, ctypes.c_void_p) for n in ("allocate", "deallocate", "reallocate", "zero_allocate",
                                                       "state")]

        class Uint8Array(ctypes.Structure):     # rcl_serialized_message_t
            _fields_ = [("buffer", ctypes.POINTER(ctypes.c_uint8)), ("buffer_length", ctypes.c_size_t),
                        ("buffer_capacity", ctypes.c_size_t), ("allocator", Allocator)]

        class Gid(ctypes.Structure):            # rmw_gid_t (RMW_GID_STORAGE_SIZE 16)
            _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * 16)]

        class MessageInfo(ctypes.Structure):    # rmw_message_info_t
            _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                        ("publication_sequence_number", ctypes.c_uint64),
                        ("reception_sequence_number", ctypes.c_uint64), ("publisher_gid", Gid),
                        ("from_intra_process", ctypes.c_bool)]

        rcu.rcutils_get_default_allocator.restype = Allocator
        rcu.rcutils_uint8_array_init.argtypes = [ctypes.POINTER(Uint8Array), ctypes.c_size_t,
                                                 ctypes.POINTER(Allocator)]
        rcu.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(Uint8Array)]
        rcl.rcl_take_serialized_message.argtypes = [ctypes.c_void_p, ctypes.POINTER(Uint8Array),
                                                    ctypes.POINTER(MessageInfo), ctypes.c_void_p]
        self.rcl, self.rcu, self.MessageInfo = rcl, rcu, MessageInfo
        self.buffer = Uint8Array()
        allocator = rcu.rcutils_get_default_allocator()
        if rcu.rcutils_uint8_array_init(ctypes.byref(self.buffer), 512, ctypes.byref(allocator)) != 0:
            raise OSError("rcutils_uint8_array_init failed")

    def take(self, subscription):
        """(bytes, gid) of the next message of ``subscription``, or None when there is none."""
        info = self.MessageInfo()
        with subscription.handle:
            ret = self.rcl.rcl_take_serialized_message(subscription.handle.pointer, self.ct.byref(self.buffer),
                                                       self.ct.byref(info), None)
        if ret != 0:
            return None       # RCL_RET_SUBSCRIPTION_TAKE_FAILED: nothing there
        return (self.ct.string_at(self.buffer.buffer, self.buffer.buffer_length),
                bytes(info.publisher_gid.data))

    def close(self):
        self.rcu.rcutils_uint8_array_fini(self.ct.byref(self.buffer))


RETRY_FAST_S = 0.001        # the helper's copy usually lands within a few ms
RETRY_FAST_FOR_S = 0.5
RETRY_SLOW_S = 0.02


class SourcePin:
    """The one publisher whose messages a topic input accepts, told by the publisher GID.

    ``wrap(handler)`` is the callback of a raw subscription on the topic: each arrival triggers
    taking the messages, with their GIDs, from a second subscription on a helper node that is
    never spun; those of the pinned publisher go to ``handler(bytes)``, the others are counted
    (``rejected``, ``on_foreign()``). ``pin_from_graph()`` pins the topic's only publisher (at the
    start); with several, the first one to send is pinned. Across processes the helper's copy may
    land a moment after the trigger: a retry timer takes it then (every 1 ms, after 0.5 s every
    20 ms, until the copies owed have come). Unavailable (another rmw,
    no librcl): ``available`` is False and ``wrap`` passes everything through, as before.
    """

    def __init__(self, node, msgtype, topic: str, qos_profile, on_foreign=None):
        from rclpy.node import Node
        self.node = node
        self.topic = topic
        self.pinned: bytes | None = None
        self.rejected = 0
        self.sources: set = set()      # every GID seen sending
        self.on_foreign = on_foreign
        self._owed = 0                 # triggers whose message the helper did not have yet
        self._retry = None
        self.closed = False
        try:
            self._rcl = _RclTake()
        except (OSError, AttributeError):
            self._rcl = None
            self.available = False
            return
        self.available = True
        self._helper = Node(f"{node.get_name()}_source_pin", context=node.context, namespace=node.get_namespace(),
                            start_parameter_services=False, enable_rosout=False)
        self._sub = self._helper.create_subscription(msgtype, topic, lambda _m: None, qos_profile, raw=True)

    def matched(self, trigger) -> bool:
        """The helper's subscription hears every publisher the topic's ``trigger`` subscription
        hears (else a command could reach the trigger and never the helper)."""
        if not self.available or self.closed:
            return True
        with self._sub.handle, trigger.handle:
            return self._sub.handle.get_publisher_count() >= trigger.handle.get_publisher_count()

    def pin_from_graph(self):
        if not self.available or self.pinned is not None:
            return
        gids = {bytes(i.endpoint_gid)[:16] for i in self.node.get_publishers_info_by_topic(self.topic)}
        if len(gids) == 1:
            self.pinned = gids.pop()

    def wrap(self, handler, active=lambda: True):
        """``active()``: pinning applies (before the start everything goes to ``handler``, which
        ignores it, so that nobody is pinned by a message sent before the run)."""
        if not self.available:
            return handler
        self._handler, self._active = handler, active

        def on_topic(data):
            if self.closed:
                handler(data)
                return
            self._owed += 1
            self._drain()
        return on_topic

    def _drain(self):
        while True:
            got = self._rcl.take(self._sub)
            if got is None:
                break
            self._owed -= 1     # may go below 0: a drain took a message whose trigger comes next
            data, gid = got
            if not self._active():
                self._handler(data)
                continue
            self.sources.add(gid)
            if self.pinned is None:
                self.pinned = gid
            if gid != self.pinned:
                self.rejected += 1
                if self.on_foreign is not None:
                    self.on_foreign()
                continue
            self._handler(data)
        if self._owed > 0 and self._retry is None:
            self._owed_since = time.monotonic()
            self._retry = self.node.create_timer(RETRY_FAST_S, self._on_retry)
        elif self._owed <= 0 and self._retry is not None:
            self._stop_retry()

    def _on_retry(self):
        self._drain()
        if self._retry is not None and self._retry.timer_period_ns < RETRY_SLOW_S * 1e9 \
                and time.monotonic() - self._owed_since > RETRY_FAST_FOR_S:
            # the copy is late (a busy machine): keep asking, less often. Giving up here would leave
            # the command in the helper's queue until the next trigger, which a lockstep run only
            # sends after the watchdog has held the step (a stale step on a slow machine).
            self._stop_retry()
            self._retry = self.node.create_timer(RETRY_SLOW_S, self._on_retry)

    def _stop_retry(self):
        self._retry.cancel()
        self.node.destroy_timer(self._retry)
        self._retry = None

    def close(self):
        if not self.available or self.closed:
            return
        self.closed = True
        if self._retry is not None:
            self._stop_retry()
        self._helper.destroy_node()
        self._rcl.close()

