"""Raw (serialized, never decoded) readers of the suite's topics, taken in batches.

The subscriptions live on an inner node that no executor serves: the owner's timer takes
whatever has arrived, in one batch, in simulation-time order. Taking from the reader's
history costs about a fifth of having the executor call back once per message. The readers
keep every message (KEEP_ALL, reliable) until taken.

Every message of the suite starts with a std_msgs/Header or a Time, so its simulation-time
stamp is read from the serialized bytes: a bag (or a live view) runs on the simulation's
time line.

Recording at the publisher (``at_publisher=True``, the in-process recorder): the suite's own
publishers register themselves (``recordable``, one line where each node creates its
publisher); each serializes a message once, publishes the bytes and hands the same bytes to
every tap attached to it. No DDS delivery to a local reader, no take (bench_record.py). A topic
none of whose publishers registered is subscribed as before (an outside controller,
``--tension-from``, the markers, /diagnostics). If another publisher joins a topic recorded at
its publishers (the graph counts more publishers than the registered ones; checked every
``GRAPH_POLL_S`` by the owner, ``check_publishers``), the tap subscribes to it and keeps from
that reader only the messages of the other publishers, told by their publisher GID, so
nothing is lost and nothing is written twice.
"""
from __future__ import annotations

import ctypes
import struct
import weakref

from . import environment  # noqa: F401
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.serialization import serialize_message

from . import qos

# topic, type, reader QoS, the QoS its publisher in the suite offers; the order breaks ties between
# equal stamps (a clock tick before its state)
SUITE_TOPICS = tuple((t.name, qos.message_class(t), qos.profile(t.reader_qos), qos.profile(t.writer_qos),
                      t.stamp_offset) for t in qos.TOPICS)
_STAMP = struct.Struct("<iI")   # after the 4-byte CDR encapsulation header: sec, nanosec
_ORDERS = 64                    # sort key: stamp * _ORDERS + the topic's place (fewer topics than this)
GRAPH_POLL_S = 0.1              # how often the owner looks for other publishers (rosbag2's topic polling: 100 ms)


def keep_all(profile: QoSProfile) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=profile.reliability,
                      durability=profile.durability)


def type_name(msgtype) -> str:
    """``pkg/msg/Name`` of a generated rclpy message class."""
    return msgtype.__module__.split(".")[0] + "/msg/" + msgtype.__name__


def _cdr_serializer(msgtype, rewrite_padding):
    """``f(msg)``: the bytes rmw's ``publish(msg)`` puts on the wire. rclpy's serialize_message
    leaves its alignment padding as the heap had it (rmw zeroes it); so a message published as an
    object (the release event, a command in a foreign frame: never the lockstep's packed bytes) is
    serialized and then written again by ``rewrite_padding(type name)``, the tap's owner's (the
    recorder's: the bag's typestore, whose padding is zero, bag/writer.py). Prepared (rosbags
    generates its code on first use) when a tap attaches, not in the middle of a run."""
    rewrite = rewrite_padding(type_name(msgtype))

    def serialize(msg) -> bytes:
        return rewrite(serialize_message(msg))
    serialize(msgtype())
    return serialize


class _Tapped:
    """A registered publisher (held weakly: its node owns it); while taps are attached its
    ``publish`` also hands them the bytes."""

    __slots__ = ("ref", "topic", "sinks", "__weakref__")

    def __init__(self, pub):
        self.ref = weakref.ref(pub)
        self.topic = pub.topic_name
        self.sinks = []         # (append, key): a tap's buffer and what the tap files the bytes under

    def attach(self, append, key, rewrite_padding):
        pub = self.ref()
        if pub is None:
            return
        self.sinks.append((append, key))
        if len(self.sinks) > 1:
            return
        sinks = self.sinks
        serialize = _cdr_serializer(pub.msg_type, rewrite_padding)
        publish_bytes = type(pub).publish.__get__(pub)      # rclpy's: bytes go out through publish_raw

        def publish(msg):
            data = msg if isinstance(msg, bytes) else serialize(msg)   # what publish(msg) would put out
            publish_bytes(data)
            for add, at in sinks:
                add((at, data))
        pub.publish = publish   # shadows the class's method on this publisher only

    def detach(self, append):
        self.sinks[:] = [s for s in self.sinks if s[0] != append]
        pub = self.ref()
        if not self.sinks and pub is not None and "publish" in vars(pub):
            del pub.publish


class _Local:
    """A context's registered publishers and the publisher-side taps listening for them."""

    def __init__(self):
        self.tapped = []
        self.taps = weakref.WeakSet()


_LOCAL = weakref.WeakKeyDictionary()     # rclpy context -> _Local


def _local(context) -> _Local:
    found = _LOCAL.get(context)
    if found is None:
        found = _LOCAL[context] = _Local()
    return found


def recordable(node, pub):
    """Register ``pub`` (a publisher of ``node``) as one of the suite's own, so that an in-process
    recorder records its messages at the publisher; returns ``pub``. Nothing changes for the
    publisher while no recorder is attached."""
    entry = _Tapped(pub)
    local = _local(node.context)
    local.tapped[:] = [e for e in local.tapped if e.ref() is not None] + [entry]
    for tap in list(local.taps):
        tap._offer(entry)
    return pub


class _Gids:
    """rmw publisher GIDs through ctypes (rclpy has none): of a local publisher, and of a message
    taken with its message info (guards._RclTake)."""

    def __init__(self):
        from rclpy.utilities import get_rmw_implementation_identifier
        from .guards import _RclTake, loaded_library
        rcl = loaded_library("librcl.so")
        rmw = loaded_library(f"lib{get_rmw_implementation_identifier()}.so")

        class Gid(ctypes.Structure):            # rmw_gid_t (RMW_GID_STORAGE_SIZE 16)
            _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * 16)]

        rcl.rcl_publisher_get_rmw_handle.restype = ctypes.c_void_p
        rcl.rcl_publisher_get_rmw_handle.argtypes = [ctypes.c_void_p]
        rmw.rmw_get_gid_for_publisher.argtypes = [ctypes.c_void_p, ctypes.POINTER(Gid)]
        self.rcl, self.rmw, self.Gid = rcl, rmw, Gid
        self.taker = _RclTake()

    def of_publisher(self, pub) -> bytes | None:
        """None: the publisher is gone (destroyed with its node: it sends nothing more)."""
        from rclpy._rclpy_pybind11 import InvalidHandle
        gid = self.Gid()
        if pub is None:
            return None
        try:
            with pub.handle:
                handle = self.rcl.rcl_publisher_get_rmw_handle(pub.handle.pointer)
                if not handle or self.rmw.rmw_get_gid_for_publisher(handle, ctypes.byref(gid)) != 0:
                    raise OSError("rmw_get_gid_for_publisher failed")
        except InvalidHandle:
            return None
        return bytes(gid.data)

    def close(self):
        self.taker.close()


class RawTap:
    """Raw readers of ``topics`` ((topic, type, reader QoS, offered QoS[, stamp offset]), ...) on a node
    of their own; the stamp offset is where the first sec/nanosec pair lies in the CDR bytes (4: a
    message that starts with a Header or Time; 8: a sequence of such, e.g. a MarkerArray).
    ``at_publisher``: a topic whose publishers in this context registered (``recordable``) before the
    tap was made is recorded at those publishers instead (see the module's text);
    ``rewrite_padding(type name)`` then gives ``f(bytes)``, the bytes of a message published as an
    object written again with zero padding (the recorder passes bag.zero_padded_cdr)."""

    def __init__(self, name: str, context, topics=SUITE_TOPICS, at_publisher: bool = False, rewrite_padding=None):
        if at_publisher and rewrite_padding is None:
            raise ValueError("a tap at the publishers needs rewrite_padding")
        self._rewrite_padding = rewrite_padding
        self.node = Node(name, context=context)   # never added to an executor
        self.readers = []
        self.declared = {}      # recorded name (/tether_state) -> (resolved topic, type name, offered QoS)
        self.at_publisher = {}  # resolved name -> [order, recorded, msgtype, reader QoS, at, [_Tapped], filter reader]
        self.filtered = []      # (order, recorded, subscription, at, local GIDs): other publishers' messages
        self._buffer = []       # ((order, recorded, at), bytes) handed over by the local publishers
        self._gids = None
        if len(topics) > _ORDERS:
            raise ValueError(f"at most {_ORDERS} topics in one tap")
        local = _local(self.node.context) if at_publisher else None
        if local is not None:
            try:
                self._gids = _Gids()
            except (OSError, AttributeError, ImportError):   # another rmw, no librcl: subscribe to everything
                local = None
        for order, (topic, msgtype, profile, offered, *offset) in enumerate(topics):
            recorded = "/" + topic.lstrip("/")
            at = offset[0] if offset else 4
            resolved = self.node.resolve_topic_name(topic)
            mine = [e for e in local.tapped if e.topic == resolved and e.ref() is not None] if local else []
            if mine:
                self.at_publisher[resolved] = [order, recorded, msgtype, profile, at, [], None]
                for entry in mine:
                    self._attach(entry)
            else:
                sub = self.node.create_subscription(msgtype, topic, lambda _m: None, keep_all(profile), raw=True)
                resolved = sub.topic_name
                self.readers.append((order, recorded, sub.handle.take_message, msgtype, at))
            self.declared[recorded] = (resolved, type_name(msgtype), offered)
        self.subscriptions = list(self.node.subscriptions)
        if local is not None:
            local.taps.add(self)
        self._local = local

    def _attach(self, entry):
        t = self.at_publisher[entry.topic]
        t[5].append(entry)
        entry.attach(self._buffer.append, (t[0], t[1], t[4]), self._rewrite_padding)

    def _offer(self, entry):
        """A publisher registered after the tap was made: recorded at it if its topic is recorded at
        publishers (a topic already subscribed to stays so: its reader hears the new one)."""
        if entry.topic in self.at_publisher:
            self._attach(entry)
            for f in self.filtered:
                if f[2].topic_name == entry.topic:
                    f[4].add(self._gids.of_publisher(entry.ref()))

    def check_publishers(self) -> int:
        """Subscribe to every topic recorded at its publishers on which the graph shows more
        publishers than the registered ones; returns how many readers of others it has. Detached
        (the recording closed): nothing more."""
        if self._local is None:
            return len(self.filtered)
        for resolved, t in self.at_publisher.items():
            if t[6] is None and self.node.count_publishers(resolved) > len(t[5]):
                sub = self.node.create_subscription(t[2], resolved, lambda _m: None, keep_all(t[3]), raw=True)
                t[6] = sub
                self.filtered.append((t[0], t[1], sub, t[4], {self._gids.of_publisher(e.ref()) for e in t[5]}))
        return len(self.filtered)

    def take(self) -> list:
        """Everything that has arrived: [(stamp_ns, topic, data), ...] in time order (equal stamps
        in the topics' order, then as they arrived). The hot path of recording: per message one
        take (or one hand-over from a local publisher) and one unpack; the order is one sort of
        integer keys (bench_record.py)."""
        batch, keys = [], []
        add, key = batch.append, keys.append
        unpack = _STAMP.unpack_from
        buffer = self._buffer
        if buffer:
            handed = buffer[:]
            del buffer[:len(handed)]            # a publish in between stays for the next take
            for (order, topic, at), data in handed:
                sec, nsec = unpack(data, at) if len(data) >= at + 8 else (0, 0)
                ts = sec * 1_000_000_000 + nsec
                add((ts, topic, data))
                key(ts * _ORDERS + order)
        for order, topic, take, msgtype, at in self.readers:
            while True:
                taken = take(msgtype, True)
                if taken is None:
                    break
                data = taken[0]
                sec, nsec = unpack(data, at) if len(data) >= at + 8 else (0, 0)
                ts = sec * 1_000_000_000 + nsec
                add((ts, topic, data))
                key(ts * _ORDERS + order)
        for order, topic, sub, at, local in self.filtered:
            while True:
                got = self._gids.taker.take(sub)
                if got is None:
                    break
                data, gid = got
                if gid in local:
                    continue                    # recorded at its publisher already
                sec, nsec = unpack(data, at) if len(data) >= at + 8 else (0, 0)
                ts = sec * 1_000_000_000 + nsec
                add((ts, topic, data))
                key(ts * _ORDERS + order)
        if len(batch) > 1:
            batch = [batch[i] for i in sorted(range(len(batch)), key=keys.__getitem__)]    # stable
        return batch

    def detach(self):
        """Stop taking from the local publishers (what they handed over stays to be taken)."""
        if self._local is not None:
            self._local.taps.discard(self)
            for t in self.at_publisher.values():
                for entry in t[5]:
                    entry.detach(self._buffer.append)
                t[5].clear()
            self._local = None

    def offered_profiles(self, topic: str) -> list:
        """The rclpy QoS profiles offered on ``topic`` (recorded name): those of its publishers
        in the ROS graph, else the one the suite's publisher of it declares."""
        resolved, _, declared = self.declared[topic]
        try:
            found = [i.qos_profile for i in self.node.get_publishers_info_by_topic(resolved)]
        except Exception:   # noqa: BLE001 - the context is shutting down: the declaration stands
            found = []
        return found or [declared]

    def destroy(self):
        self.detach()
        self.node.destroy_node()
        if self._gids is not None:
            self._gids.close()
            self._gids = None
