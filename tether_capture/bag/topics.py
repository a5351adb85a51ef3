"""What the suite's bags carry: topic -> type (as recorded, absolute names), from the one topic
table (tether_capture/topics.py, plain data: importing it does not load rclpy)."""
from ..topics import RECORDED_TYPES, TOPIC_RELEASE, TOPIC_STATE

SCENARIO_TOPIC = "/tether_capture/scenario"
SCENARIO_TYPE = "std_msgs/msg/String"

SUITE_TOPICS = dict(RECORDED_TYPES)
STATE_TOPIC = "/" + TOPIC_STATE
RELEASE_TOPIC = "/" + TOPIC_RELEASE
