"""What the suite's bags carry: topic -> type (as recorded, absolute names).

TODO(integrator): this is the bag's view of the suite's topic table; once ros/qos.py holds the
single table (issue 17), derive this from it (the bag package must stay importable without rclpy).
"""
SCENARIO_TOPIC = "/tether_capture/scenario"
SCENARIO_TYPE = "std_msgs/msg/String"

SUITE_TOPICS = {
    "/tether_state": "tether_capture_msgs/msg/TetherState",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/tension_command": "tether_capture_msgs/msg/TensionCommand",
    "/length_command": "tether_capture_msgs/msg/LengthCommand",
    "/step_ack": "tether_capture_msgs/msg/StepAck",
    "/release_event": "tether_capture_msgs/msg/ReleaseEvent",
}
STATE_TOPIC = "/tether_state"
RELEASE_TOPIC = "/release_event"
