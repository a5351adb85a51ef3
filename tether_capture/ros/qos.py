"""The suite's topics as the nodes use them: the topic table and its QoS profiles
(documented in docs/interfaces.md).

The table (``TOPICS``, the names, ``RECORDED_TYPES``) is tether_capture/topics.py, plain data
below ros/ and bag/; this module adds what a node needs of it: the QoS profiles each entry names
(built at first use, with rclpy), the message classes, and what the ROS graph says of a topic.
"""
from __future__ import annotations

import os

from ..topics import (RECORDED_TYPES, TOPIC_ACK, TOPIC_CLOCK, TOPIC_DIAGNOSTICS, TOPIC_LENGTH,  # noqa: F401
                      TOPIC_MARKERS, TOPIC_RELEASE, TOPIC_STATE, TOPIC_TENSION, TOPICS, Topic)


def message_class(topic: Topic):
    """The rclpy message class of ``topic`` (imports its package)."""
    return type_class(topic.type)


def type_class(msgtype: str):
    """The rclpy message class of ``package/msg/Name`` (imports its package)."""
    import importlib
    pkg, _, name = msgtype.split("/")
    from . import environment  # noqa: F401  (before the message packages: a venv install finds them)
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def profile_from_recorded(mapping: dict):
    """An rclpy QoSProfile from a bag's recorded offered profile (rosbag2's mapping, bag/metadata.py)."""
    from . import environment  # noqa: F401
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

    def dur(d):
        ns = int(d.get("sec", 0)) * 1_000_000_000 + int(d.get("nsec", 0))
        return Duration(nanoseconds=0 if ns >= 2**63 - 1 else ns)     # infinite: unset, as on the wire

    def policy(enum, key, default):
        # what discovery does not carry (history, depth: "unknown", 0) or a value not known: the suite's
        name = str(mapping.get(key, default)).upper()
        return enum[name] if name in enum.__members__ and name not in ("UNKNOWN", "SYSTEM_DEFAULT") else enum[default]
    depth = int(mapping.get("depth", 0) or 0)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth if depth > 0 else _profiles()["STREAM"].depth,
                      reliability=policy(ReliabilityPolicy, "reliability", "RELIABLE"),
                      durability=policy(DurabilityPolicy, "durability", "VOLATILE"),
                      deadline=dur(mapping.get("deadline", {})), lifespan=dur(mapping.get("lifespan", {})),
                      liveliness=policy(LivelinessPolicy, "liveliness", "AUTOMATIC"),
                      liveliness_lease_duration=dur(mapping.get("liveliness_lease_duration", {})),
                      avoid_ros_namespace_conventions=bool(mapping.get("avoid_ros_namespace_conventions", False)))


def profile(name: str):
    """The QoS profile called ``name`` (a Topic's writer_qos or reader_qos)."""
    return _profiles()[name]


_PROFILES = {}


def lockstep_reader_reliability(env):
    """BEST_EFFORT when ``env`` (os.environ) keeps discovery on this host (ROS_AUTOMATIC_DISCOVERY_RANGE
    LOCALHOST, which the suite sets unless the user chose otherwise, and no ROS_STATIC_PEERS),
    else RELIABLE."""
    from rclpy.qos import ReliabilityPolicy
    local = (env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() == "LOCALHOST"
             and not env.get("ROS_STATIC_PEERS", "").strip())
    return ReliabilityPolicy.BEST_EFFORT if local else ReliabilityPolicy.RELIABLE


def _profiles() -> dict:
    if not _PROFILES:
        from . import environment  # noqa: F401
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        _PROFILES.update(
            # States and commands: reliable; lockstep keeps at most one message per topic in
            # flight, so the depth only matters in free_run.
            STREAM=QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE),
            # The suite's own readers of the lockstep topics (the release monitor's and the controller's
            # states, the dynamics' acks, tensions and lengths), with the writers reliable, so that a
            # reliable reader (a recorder, an outside controller) still gets every message resent.
            # Best effort while the graph is this host's alone (lockstep_reader_reliability): the
            # lockstep keeps one message in flight per topic, Fast DDS's shared-memory transport
            # drops a best-effort sample only when a reader's queue is full, and a reliable reader's
            # acknowledgements wake the other process between the steps (docs/interfaces.md, "what
            # they cost"). Reliable when another host can take part, where UDP can lose a message.
            LOCKSTEP_READER=QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                                       reliability=lockstep_reader_reliability(os.environ),
                                       durability=DurabilityPolicy.VOLATILE),
            # The release event: one message, kept for late joiners.
            LATCHED=QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL),
            # Readers of the release event keep more than one: a stray event must not push out the real one.
            LATCHED_READER=QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                                      reliability=ReliabilityPolicy.RELIABLE,
                                      durability=DurabilityPolicy.TRANSIENT_LOCAL),
            CLOCK=QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE),
            # Free run's timing account: about 1 Hz; rclpy's default profile (keep last 10).
            DIAGNOSTICS=QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.VOLATILE),
            # Simulation control's wake-up (ros/sim_control/control.py): one message takes up every queued
            # request; kept for a late match (a call right after the start, before the helper's
            # publisher and the node's subscription have matched, is not lost).
            WAKE=QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL))
    return _PROFILES


def __getattr__(name):
    """qos.STREAM, qos.LOCKSTEP_READER, qos.LATCHED, qos.LATCHED_READER, qos.CLOCK, qos.DIAGNOSTICS, qos.WAKE: built at first use."""
    if name in ("STREAM", "LOCKSTEP_READER", "LATCHED", "LATCHED_READER", "CLOCK", "DIAGNOSTICS", "WAKE"):
        return _profiles()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def fully_qualified(namespace: str, name: str) -> str:
    return namespace.rstrip("/") + "/" + name


def _as_on_the_wire(profile):
    """``profile`` as the graph reports an endpoint created with it (unset durations: infinite),
    so that the compatibility check compares like with like."""
    from rclpy.duration import Infinite
    from rclpy.qos import LivelinessPolicy, QoSProfile
    return QoSProfile(history=profile.history, depth=profile.depth, reliability=profile.reliability,
                      durability=profile.durability, deadline=Infinite, lifespan=Infinite,
                      liveliness=LivelinessPolicy.AUTOMATIC, liveliness_lease_duration=Infinite)


def publisher_nodes(node, topic: str, reader_qos) -> set:
    """Fully qualified names of the nodes with a publisher on the resolved ``topic`` that a
    reader with ``reader_qos`` can hear (an incompatible-QoS publisher is not one)."""
    from rclpy.qos import QoSCompatibility, qos_check_compatible
    return {fully_qualified(i.node_namespace, i.node_name) for i in node.get_publishers_info_by_topic(topic)
            if qos_check_compatible(i.qos_profile, _as_on_the_wire(reader_qos))[0] != QoSCompatibility.ERROR}


def subscriber_nodes(node, topic: str, writer_qos) -> set:
    """Fully qualified names of the nodes with a subscription on ``topic`` that hears ``writer_qos``."""
    from rclpy.qos import QoSCompatibility, qos_check_compatible
    return {fully_qualified(i.node_namespace, i.node_name) for i in node.get_subscriptions_info_by_topic(topic)
            if qos_check_compatible(_as_on_the_wire(writer_qos), i.qos_profile)[0] != QoSCompatibility.ERROR}
