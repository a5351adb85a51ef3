"""Raw (serialized, never decoded) readers of the suite's topics, taken in batches.

The subscriptions live on an inner node that no executor serves: the owner's timer takes
whatever has arrived, in one batch, in simulation-time order. Taking from the reader's
history costs about a fifth of having the executor call back once per message. The readers
keep every message (KEEP_ALL, reliable) until taken.

Every message of the suite starts with a std_msgs/Header or a Time, so its simulation-time
stamp is read from the serialized bytes: a bag (or a live view) runs on the simulation's
time line.
"""
from __future__ import annotations

import struct

from . import environment  # noqa: F401
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile

from . import qos

# topic, type, reader QoS, the QoS its publisher in the suite offers; the order breaks ties between
# equal stamps (a clock tick before its state)
SUITE_TOPICS = tuple((t.name, qos.message_class(t), qos.profile(t.reader_qos), qos.profile(t.writer_qos),
                      t.stamp_offset) for t in qos.TOPICS)
_STAMP = struct.Struct("<iI")   # after the 4-byte CDR encapsulation header: sec, nanosec
_ORDERS = 64                    # sort key: stamp * _ORDERS + the topic's place (fewer topics than this)


def keep_all(profile: QoSProfile) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=profile.reliability,
                      durability=profile.durability)


def type_name(msgtype) -> str:
    """``pkg/msg/Name`` of a generated rclpy message class."""
    return msgtype.__module__.split(".")[0] + "/msg/" + msgtype.__name__


class RawTap:
    """Raw readers of ``topics`` ((topic, type, reader QoS, offered QoS[, stamp offset]), ...) on a node
    of their own; the stamp offset is where the first sec/nanosec pair lies in the CDR bytes (4: a
    message that starts with a Header or Time; 8: a sequence of such, e.g. a MarkerArray)."""

    def __init__(self, name: str, context, topics=SUITE_TOPICS):
        self.node = Node(name, context=context)   # never added to an executor
        self.readers = []
        self.declared = {}      # recorded name (/tether_state) -> (resolved topic, type name, offered QoS)
        if len(topics) > _ORDERS:
            raise ValueError(f"at most {_ORDERS} topics in one tap")
        for order, (topic, msgtype, profile, offered, *offset) in enumerate(topics):
            sub = self.node.create_subscription(msgtype, topic, lambda _m: None, keep_all(profile), raw=True)
            recorded = "/" + topic.lstrip("/")
            self.readers.append((order, recorded, sub.handle.take_message, msgtype, offset[0] if offset else 4))
            self.declared[recorded] = (sub.topic_name, type_name(msgtype), offered)
        self.subscriptions = list(self.node.subscriptions)

    def take(self) -> list:
        """Everything that has arrived: [(stamp_ns, topic, data), ...] in time order (equal stamps
        in the topics' order, then as they arrived). The hot path of recording: per message one
        take and one unpack; the order is one sort of integer keys (bench_record.py)."""
        batch, keys = [], []
        add, key = batch.append, keys.append
        unpack = _STAMP.unpack_from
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
        if len(batch) > 1:
            batch = [batch[i] for i in sorted(range(len(batch)), key=keys.__getitem__)]    # stable
        return batch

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
        self.node.destroy_node()
