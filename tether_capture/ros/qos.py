"""QoS profiles of the suite's topics (documented in docs/interfaces.md)."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# States and commands: reliable; lockstep keeps at most one message per topic in
# flight, so the depth only matters in free_run.
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
# The release event: one message, kept for late joiners.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Readers of the release event keep more than one: a stray event must not push out the real one.
LATCHED_READER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)

TOPIC_STATE = "tether_state"
TOPIC_TENSION = "tension_command"
TOPIC_LENGTH = "length_command"
TOPIC_RELEASE = "release_event"
TOPIC_ACK = "step_ack"
TOPIC_CLOCK = "/clock"
