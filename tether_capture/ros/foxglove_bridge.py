"""foxglove_bridge: the suite's topics, live, to the Foxglove app over its WebSocket protocol.

Uses foxglove-sdk (an optional dependency: ``pip install 'tether_capture[foxglove]'``; ``make
setup`` installs it). Every topic of the suite (and ``tether_markers``, see ros/markers.py) is
a Foxglove channel with message encoding ``cdr`` and a ``ros2msg`` schema, the full definition
text with its dependencies, as rosbag2 records it in an MCAP schema; the messages are the raw
CDR bytes taken from DDS (ros/raw_tap.py), never decoded or re-encoded, logged at their
simulation-time stamp. Channels carry the type hash (``topic_type_hash``) as MCAP channels do.

``wait_for_client``: the run does not start until a client has subscribed to ``/tether_state``,
so that the first state is not missed (the server keeps no history for late joiners). The
server buffers up to ``backlog`` messages per client before it drops the oldest (a live view
of a lockstep run that outpaces the client).
"""
from __future__ import annotations

import threading
import time

from . import environment  # noqa: F401
from rclpy.node import Node

from ..core import InputError
from . import qos
from .raw_tap import SUITE_TOPICS, RawTap, type_name

DEFAULT_PORT = 8765
POLL_INTERVAL_S = 0.005
BACKLOG = 1 << 17
TOPICS = SUITE_TOPICS             # the one topic table (ros/qos.py), tether_markers included


def require_foxglove():
    try:
        import foxglove
        from foxglove.websocket import Capability, ServerListener
    except ImportError:
        raise InputError("foxglove", "foxglove-sdk", "installed: pip install 'tether_capture[foxglove]' "
                                                     "(or foxglove-sdk)") from None
    return foxglove, Capability, ServerListener


class FoxgloveBridgeNode(Node):
    def __init__(self, port: int = DEFAULT_PORT, *, host: str = "127.0.0.1", context=None,
                 backlog: int = BACKLOG, poll_interval_s: float = POLL_INTERVAL_S, name: str = "foxglove_bridge"):
        from ..bag.types import definition_and_hash, typestore

        foxglove, Capability, ServerListener = require_foxglove()
        if not (isinstance(port, int) and 0 <= port <= 65535):
            raise InputError("foxglove", port, "a TCP port 0 ... 65535 (0: any free one)")
        super().__init__(name, context=context)
        self._subscribed = threading.Event()
        self.client_ids = set()
        bridge = self

        class Listener(ServerListener):
            def on_subscribe(self, client, channel):
                bridge.client_ids.add(client.id)
                if channel.topic == "/" + qos.TOPIC_STATE:
                    bridge._subscribed.set()

        self.fx = foxglove.Context()
        try:
            self.server = foxglove.start_server(name="tether_capture", host=host, port=port, context=self.fx,
                                                server_listener=Listener(), capabilities=[Capability.Time],
                                                supported_encodings=["cdr"], message_backlog_size=backlog)
        except Exception as exc:   # noqa: BLE001 - the port taken, the host not ours
            super().destroy_node()
            raise InputError("foxglove", port, f"a free TCP port on {host} ({exc})") from None
        self.port = self.server.port
        self._tap = RawTap(name + "_tap", context, TOPICS)
        self.tap_subscriptions = self._tap.subscriptions
        store = typestore()
        self.channels = {}
        for topic, (_resolved, msgtype, _offered) in self._tap.declared.items():
            text, rihs01 = definition_and_hash(store, msgtype)
            self.channels[topic] = foxglove.Channel(
                topic, message_encoding="cdr", context=self.fx, metadata={"topic_type_hash": rihs01},
                schema=foxglove.Schema(name=msgtype, encoding="ros2msg", data=text.encode()))
        self.forwarded = {t: 0 for t in self.channels}
        self.create_timer(poll_interval_s, self.poll)
        self.closed = False

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def wait_for_client(self, stop=None, timeout_s: float | None = None) -> bool:
        """Block until a client has subscribed to /tether_state (True), ``stop()`` is true or the
        timeout has passed (False)."""
        t_end = None if timeout_s is None else time.monotonic() + timeout_s
        while not self._subscribed.wait(0.05):
            if (stop is not None and stop()) or (t_end is not None and time.monotonic() > t_end):
                return False
        return True

    def poll(self) -> int:
        """Forward everything that has arrived; returns the count."""
        if self.closed:
            return 0
        batch = self._tap.take()
        for ts, topic, data in batch:
            self.channels[topic].log(data, log_time=ts)
            self.forwarded[topic] += 1
        if batch:
            self.server.broadcast_time(batch[-1][0])
        return len(batch)

    def close(self):
        if not self.closed:
            while self.poll():
                pass
            self.closed = True
            self.server.stop()

    def destroy_node(self):
        self.close()
        self._tap.destroy()
        return super().destroy_node()


def live_view_nodes(scen, port: int = DEFAULT_PORT, *, wait_for_client: bool = False, stop=None, on_ready=None):
    """The extra nodes (``run_suite(extra_nodes=...)``) of a live view of ``scen``: the markers and
    the bridge. ``wait_for_client``: the bridge's factory returns only once a client subscribed
    (or ``stop()``); ``on_ready(bridge)`` is called as soon as the server listens (to print its URL)."""
    from ..data import planet_radius
    from .markers import MarkerNode

    radius = planet_radius(scen["planet"])

    def bridge(ctx):
        node = FoxgloveBridgeNode(port, context=ctx)
        if on_ready is not None:
            on_ready(node)
        if wait_for_client:
            node.wait_for_client(stop)
        return node
    return [lambda ctx: MarkerNode(radius, context=ctx), bridge]
