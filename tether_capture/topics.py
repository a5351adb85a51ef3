"""The suite's topics: the one topic table, plain data (documented in docs/interfaces.md).

``TOPICS`` is every topic the suite publishes: the nodes name their topics from it (through
ros/qos.py, which adds the QoS profiles the names in it refer to), the recorder records exactly
these, the live view serves them (ros/raw_tap.py), the topic table of docs/interfaces.md lists
them (a test compares), and a bag is checked against it (``RECORDED_TYPES``, bag/topics.py). It
sits below both ros/ and bag/ and imports nothing, so that reading it (bag tools, replay) loads
no rclpy and the two cannot disagree.
"""
from __future__ import annotations

from typing import NamedTuple

TOPIC_STATE = "tether_state"                    # the truth (what is scored and recorded)
TOPIC_STATE_MEASURED = "tether_state/measured"  # what the controller reads, with a sensor model (core/sensor.py)
TOPIC_TENSION = "tension_command"
TOPIC_LENGTH = "length_command"
TOPIC_RELEASE = "release_event"
TOPIC_ACK = "step_ack"
TOPIC_CLOCK = "/clock"
TOPIC_DIAGNOSTICS = "/diagnostics"      # free run's timing (ros/sim_control/free_run.py), absolute as ROS nodes publish it
TOPIC_MARKERS = "tether_markers"        # the live view's 3-D markers (ros/nodes/markers.py, run --foxglove)


def controller_state_topic(sensor) -> str:
    """The states a controller (the built-in one, a bag's playback) answers: the measured ones
    when the scenario has a sensor model, else the truth."""
    return TOPIC_STATE_MEASURED if sensor else TOPIC_STATE


class Topic(NamedTuple):
    name: str          # as the nodes use it: relative (it follows a namespace) or absolute (/clock)
    type: str          # the message type, package/msg/Name
    writer_qos: str    # the name of the publishers' profile in ros/qos.py
    reader_qos: str    # ... and of a subscriber's that must hear everything (the recorder's)
    stamp_offset: int = 4   # where the first sec/nanosec pair lies in the CDR bytes: 4 (after the
    #                         encapsulation header: a message that starts with a Header or Time),
    #                         8 (a sequence of such, e.g. a MarkerArray)

    @property
    def recorded_name(self) -> str:
        """The name in a bag recorded without a namespace."""
        return "/" + self.name.lstrip("/")


# In the recorder's order (messages with the same time stamp are written in this order).
TOPICS = (
    Topic(TOPIC_CLOCK, "rosgraph_msgs/msg/Clock", "CLOCK", "CLOCK"),
    Topic(TOPIC_STATE, "tether_capture_msgs/msg/TetherState", "STREAM", "STREAM"),
    Topic(TOPIC_STATE_MEASURED, "tether_capture_msgs/msg/TetherState", "STREAM", "STREAM"),
    Topic(TOPIC_LENGTH, "tether_capture_msgs/msg/LengthCommand", "STREAM", "STREAM"),
    Topic(TOPIC_TENSION, "tether_capture_msgs/msg/TensionCommand", "STREAM", "STREAM"),
    Topic(TOPIC_ACK, "tether_capture_msgs/msg/StepAck", "STREAM", "STREAM"),
    Topic(TOPIC_RELEASE, "tether_capture_msgs/msg/ReleaseEvent", "LATCHED", "LATCHED_READER"),
    Topic(TOPIC_DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", "DIAGNOSTICS", "DIAGNOSTICS"),
    Topic(TOPIC_MARKERS, "visualization_msgs/msg/MarkerArray", "STREAM", "STREAM", 8),
)
# recorded topic name -> message type, what a bag of the suite holds
RECORDED_TYPES = {t.recorded_name: t.type for t in TOPICS}
