"""foxglove_bridge: the suite's topics, live, to the Foxglove app over its WebSocket protocol.

Uses foxglove-sdk (an optional dependency: ``pip install 'tether_capture[foxglove]'``; ``make
setup`` installs it). Every topic of the suite (and ``tether_markers``, see ros/nodes/markers.py) is
a Foxglove channel with message encoding ``cdr`` and a ``ros2msg`` schema, the full definition
text with its dependencies, as rosbag2 records it in an MCAP schema; the messages are the raw
CDR bytes taken from DDS (ros/raw_tap.py), never decoded or re-encoded, logged at their
simulation-time stamp. Channels carry the type hash (``topic_type_hash``) as MCAP channels do.

``wait_for_client``: the run does not start until a client has subscribed to ``/tether_state``,
so that the first state is not missed (the server keeps no history for late joiners). The
server buffers up to ``backlog`` messages per client before it drops the oldest (a live view
of a lockstep run that outpaces the client).

Parameters and services (the Foxglove ``parameters`` and ``services`` capabilities): the bridge
is an adapter to the ROS endpoints that exist, never a second copy of them. A Foxglove parameter
``<controller>.<name>`` (``/tether_controller.k1``, the node's fully qualified name, a dot, the
parameter's name, as ROS 2's foxglove_bridge names them) is read and set through the controller
node's own ROS parameter services, so the controller's descriptors and checks decide (a refused
set reads back the old value and its reason goes out as a status message). The simulation-control
services of the dynamics node (ros/sim_control/services.py's ``SERVICES`` but ``load_world``, which
rebuilds the suite and so the bridge) are Foxglove services named as the ROS services, with
``cdr`` requests and responses and their ``ros2msg`` schemas; a call is forwarded to the ROS
service and its answer sent back as it came. Both wait at most ``call_timeout_s``.

At the end of a run the server stays up until every subscribed client has disconnected, at most
``linger_s``: stopping it at once would cut off what is still queued for a client that is
behind (a busy machine), and the client would miss the last states and the release.
"""
from __future__ import annotations

import array
import sys
import threading
import time

from . import environment  # noqa: F401
from rclpy.node import Node

from rcl_interfaces.msg import ParameterType as ParameterType_
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.serialization import deserialize_message, serialize_message

from ..core import InputError
from . import qos
from .nodes.controller import ROLE as CONTROLLER
from .nodes.dynamics import ROLE as DYNAMICS
from .raw_tap import SUITE_TOPICS, RawTap, type_name
from .sim_control import SERVICES

DEFAULT_PORT = 8765
POLL_INTERVAL_S = 0.005
LINGER_S = 5.0
SUBSCRIBE_SETTLE_S = 0.2
SUBSCRIBE_SETTLE_MAX_S = 2.0
BACKLOG = 1 << 17
TOPICS = SUITE_TOPICS             # the one topic table (ros/qos.py), tether_markers included
CALL_TIMEOUT_S = 300.0            # a forwarded call (a StepSimulation of many lockstep steps)
NOT_FORWARDED = ("load_world",)   # it rebuilds the suite, this bridge with it: from the command line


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
                 linger_s: float = LINGER_S, controller: str = CONTROLLER, dynamics: str = DYNAMICS,
                 call_timeout_s: float = CALL_TIMEOUT_S):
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

            def on_get_parameters(self, client, param_names, request_id=None):
                return bridge.get_parameters(param_names)

            def on_set_parameters(self, client, parameters, request_id=None):
                return bridge.set_parameters(parameters)

        self.call_timeout_s = call_timeout_s
        self._params = AsyncParameterClient(self, controller)
        self.controller_name = self.resolve_service_name(controller)
        self._status_level = foxglove.StatusLevel.Warning
        services = self._forwarded_services(foxglove, dynamics)
        self.fx = foxglove.Context()
        try:
            self.server = foxglove.start_server(name="tether_capture", host=host, port=port, context=self.fx,
                                                server_listener=Listener(),
                                                capabilities=[Capability.Time, Capability.Parameters,
                                                              Capability.Services],
                                                services=services,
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

    # --- parameters and services: forwarded to the ROS endpoints (SDK threads) -----------------
    def _forwarded_services(self, foxglove, dynamics: str) -> list:
        from ..bag.types import service_schemas
        out = []
        for name, srv in SERVICES:
            if name in NOT_FORWARDED:
                continue
            client = self.create_client(srv, f"{dynamics}/{name}")
            srvtype = srv.__module__.split(".")[0] + "/srv/" + srv.__name__
            request, response = (foxglove.MessageSchema(encoding="cdr", schema=foxglove.Schema(
                name=n, encoding="ros2msg", data=text.encode())) for n, text in service_schemas(srvtype))
            out.append(foxglove.Service(self.resolve_service_name(client.srv_name), schema=foxglove.ServiceSchema(
                srvtype, request=request, response=response), handler=self._forward(client, srv)))
        return out

    def _wait(self, future, what: str):
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(self.call_timeout_s):
            raise RuntimeError(f"{what}: no answer within {self.call_timeout_s:g} s")
        return future.result()

    def _forward(self, client, srv):
        def handler(request) -> bytes:
            if not client.service_is_ready():
                raise RuntimeError(f"{client.srv_name} is not offered (is the simulation running?)")
            req = deserialize_message(bytes(request.payload), srv.Request)
            return serialize_message(self._wait(client.call_async(req), client.srv_name))
        return handler

    def _report(self, exc: Exception):
        self.server.publish_status(f"parameters of {self.controller_name}: {exc}", self._status_level)

    def _ros_names(self, names) -> list:
        prefix = self.controller_name + "."
        return [n[len(prefix):] for n in names if n.startswith(prefix)]

    def _read(self, ros_names: list) -> list:
        """The controller's parameters (every one when ``ros_names`` is empty) as Foxglove ones."""
        from foxglove import Parameter, ParameterType
        if not ros_names:
            ros_names = list(self._wait(self._params.list_parameters(), "list_parameters").result.names)
        values = self._wait(self._params.get_parameters(ros_names), "get_parameters").values
        out = []
        for name, value in zip(ros_names, values):
            py = parameter_value_to_python(value)
            if py is None:
                continue
            hint = ParameterType.Float64 if value.type == ParameterType_.PARAMETER_DOUBLE else None
            py = list(py) if isinstance(py, (tuple, array.array)) else py
            out.append(Parameter(f"{self.controller_name}.{name}", value=py, type=hint))
        return out

    def get_parameters(self, names) -> list:
        try:
            if names and not self._ros_names(names):
                return []
            return self._read(self._ros_names(names))
        except Exception as exc:   # noqa: BLE001 - the SDK answers nothing; the client sees why
            self._report(exc)
            return []

    def set_parameters(self, parameters) -> list:
        """Set them on the controller, answer with what it holds afterwards (its checks decide)."""
        from rclpy.parameter import Parameter as RosParameter
        wanted = {p.name[len(self.controller_name) + 1:]: p.get_value() for p in parameters
                  if p.name.startswith(self.controller_name + ".")}
        try:
            if not wanted:
                return []
            current = {p.name: p.get_value() for p in self._read(list(wanted))}
            ros = []
            for name, value in wanted.items():
                if isinstance(current.get(name), float) and isinstance(value, int) and not isinstance(value, bool):
                    value = float(value)        # JSON's 40 for a double parameter's 40.0
                ros.append(RosParameter(name, value=value))
            results = self._wait(self._params.set_parameters(ros), "set_parameters").results
            for name, r in zip(wanted, results):
                if not r.successful:
                    self._report(RuntimeError(f"{name} refused: {r.reason}"))
            return self._read(list(wanted))
        except Exception as exc:   # noqa: BLE001
            self._report(exc)
            return []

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
    from .nodes.markers import MarkerNode

    radius = planet_radius(scen["planet"])

    def bridge(ctx):
        node = FoxgloveBridgeNode(port, context=ctx, linger_s=linger_s)
        if on_ready is not None:
            on_ready(node)
        if wait_for_client:
            node.wait_for_client(stop)
        return node
    return [lambda ctx: MarkerNode(radius, context=ctx), bridge]
