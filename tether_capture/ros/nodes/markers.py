"""tether_markers: visualization_msgs markers of the manoeuvre, for a 3-D panel (Foxglove, RViz).

For every TetherState: the planet (a sphere of its mean radius at the origin), the main
spacecraft m1 and the payload m2 (spheres at their positions) and the tether between them (a
line; deleted once released), all in the state's own frame (header.frame_id,
"planet_inertial") and stamp. The end masses are drawn L/10 across and the tether L/100 wide
(L the nominal tether length) so that they can be seen when the view is zoomed onto the
system; the planet is to scale. Nothing is computed here: positions are the state's.
"""
from __future__ import annotations

from .. import environment  # noqa: F401
from rclpy.node import Node
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from tether_capture_msgs.msg import TetherState
from visualization_msgs.msg import Marker, MarkerArray

from .. import qos

TOPIC_MARKERS = qos.TOPIC_MARKERS
NAMESPACE = "tether_capture"
PLANET, MAIN, PAYLOAD, TETHER = 0, 1, 2, 3
_COLOURS = {PLANET: (0.85, 0.65, 0.35, 1.0), MAIN: (0.55, 0.65, 0.85, 1.0), PAYLOAD: (0.35, 0.85, 0.45, 1.0),
            TETHER: (0.95, 0.95, 0.95, 1.0)}


def _marker(state, mid: int, mtype: int, scale: float) -> Marker:
    m = Marker(ns=NAMESPACE, id=mid, type=mtype, action=Marker.ADD)
    m.header.frame_id = state.header.frame_id
    m.header.stamp = state.header.stamp
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = float(scale)
    m.color = ColorRGBA(r=_COLOURS[mid][0], g=_COLOURS[mid][1], b=_COLOURS[mid][2], a=_COLOURS[mid][3])
    return m


def _at(m: Marker, v) -> Marker:
    m.pose.position.x, m.pose.position.y, m.pose.position.z = v.x, v.y, v.z
    return m


def state_markers(state, planet_radius_m: float) -> MarkerArray:
    """The markers of one TetherState (rclpy message)."""
    size = state.nominal_length / 10.0
    planet = _marker(state, PLANET, Marker.SPHERE, 2.0 * planet_radius_m)
    main = _at(_marker(state, MAIN, Marker.SPHERE, size), state.main_spacecraft.position)
    payload = _at(_marker(state, PAYLOAD, Marker.SPHERE, size), state.payload.position)
    tether = _marker(state, TETHER, Marker.LINE_LIST, state.nominal_length / 100.0)
    if state.released:
        tether.action = Marker.DELETE
    else:
        p1, p2 = state.main_spacecraft.position, state.payload.position
        tether.points = [Point(x=p1.x, y=p1.y, z=p1.z), Point(x=p2.x, y=p2.y, z=p2.z)]
    return MarkerArray(markers=[planet, main, payload, tether])


class MarkerNode(Node):
    """Publishes ``tether_markers`` (MarkerArray) for every ``tether_state``."""

    def __init__(self, planet_radius_m: float, *, context=None, name: str = "tether_markers"):
        super().__init__(name, context=context)
        self.planet_radius_m = float(planet_radius_m)
        self.pub = self.create_publisher(MarkerArray, TOPIC_MARKERS, qos.STREAM)
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_state, qos.STREAM)
        self.published = 0

    def on_state(self, msg: TetherState):
        self.pub.publish(state_markers(msg, self.planet_radius_m))
        self.published += 1
