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

At the end of a run the server stays up until every subscribed client has disconnected, at most
``linger_s``: stopping it at once would cut off what is still queued for a client that is
behind (a busy machine), and the client would miss the last states and the release.
"""
from __future__ import annotations

import sys
import threading
import time

from . import environment  # noqa: F401
from rclpy.node import Node

from ..core import InputError
from . import qos
from .raw_tap import SUITE_TOPICS, RawTap, type_name

DEFAULT_PORT = 8765
POLL_INTERVAL_S = 0.005
LINGER_S = 5.0
SUBSCRIBE_SETTLE_S = 0.2
SUBSCRIBE_SETTLE_MAX_S = 2.0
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
                 backlog: int = BACKLOG, poll_interval_s: float = POLL_INTERVAL_S, name: str = "foxglove_bridge",
                 linger_s: float = LINGER_S):
        from ..bag.types import definition_and_hash, typestore

        foxglove, Capability, ServerListener = require_foxglove()
        if not (isinstance(port, int) and 0 <= port <= 65535):
            raise InputError("foxglove", port, "a TCP port 0 ... 65535 (0: any free one)")
        super().__init__(name, context=context)
        self._subscribed = threading.Event()
        self.client_ids = set()
        self.linger_s = linger_s
        self._lock = threading.Lock()
        self._client_channels = set()     # (client id, channel id) now subscribed (not rclpy's _subscriptions)
        self._no_subscriber = threading.Event()
        self._no_subscriber.set()
        self._last_subscribe = 0.0
        bridge = self

        class Listener(ServerListener):
            def on_subscribe(self, client, channel):
                with bridge._lock:
                    bridge.client_ids.add(client.id)
                    bridge._client_channels.add((client.id, channel.id))
                    bridge._no_subscriber.clear()
                    bridge._last_subscribe = time.monotonic()
                if channel.topic == "/" + qos.TOPIC_STATE:
                    bridge._subscribed.set()

            def on_unsubscribe(self, client, channel):   # also called when a client disconnects
                with bridge._lock:
                    bridge._client_channels.discard((client.id, channel.id))
                    if not bridge._client_channels:
                        bridge._no_subscriber.set()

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
        # a client subscribes its panels' channels one after another: let the others follow
        # (at most SUBSCRIBE_SETTLE_MAX_S), so that their first messages are not dropped
        t_max = time.monotonic() + SUBSCRIBE_SETTLE_MAX_S
        while time.monotonic() - self._last_subscribe < SUBSCRIBE_SETTLE_S and time.monotonic() < t_max:
            time.sleep(0.02)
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
        """Forward what is left, let the clients take what is queued for them (until they have
        all disconnected, at most ``linger_s``), then stop the server."""
        if not self.closed:
            try:
                while self.poll():
                    pass
                if not self._no_subscriber.is_set():
                    print(f"live view: run finished; serving queued messages until the client disconnects "
                          f"(at most {self.linger_s:g} s)", file=sys.stderr, flush=True)
                    self._no_subscriber.wait(self.linger_s)
            finally:
                self.closed = True
                self.server.stop()

    def destroy_node(self):
        self.close()
        self._tap.destroy()
        return super().destroy_node()


def live_view_nodes(scen, port: int = DEFAULT_PORT, *, wait_for_client: bool = False, stop=None, on_ready=None,
                    linger_s: float = LINGER_S):
    """The extra nodes (``run_suite(extra_nodes=...)``) of a live view of ``scen``: the markers and
    the bridge. ``wait_for_client``: the bridge's factory returns only once a client subscribed
    (or ``stop()``); ``on_ready(bridge)`` is called as soon as the server listens (to print its URL);
    ``linger_s``: how long the server waits at the end for its clients to disconnect."""
    from ..data import planet_radius
    from .markers import MarkerNode

    radius = planet_radius(scen["planet"])

    def bridge(ctx):
        node = FoxgloveBridgeNode(port, context=ctx, linger_s=linger_s)
        if on_ready is not None:
            on_ready(node)
        if wait_for_client:
            node.wait_for_client(stop)
        return node
    return [lambda ctx: MarkerNode(radius, context=ctx), bridge]
