"""Rosbag2 bags of the suite: written with the ``mcap`` package's public writer (MCAP) or the
standard library (sqlite3), read with the pure-Python ``rosbags`` library.

No ROS runtime is needed to read what the suite writes: the message definitions
are embedded in the bag, and so are the resolved scenario (every parameter) and
the software version, in the bag's metadata (``custom_data``) and on the topic
``/tether_capture/scenario`` (std_msgs/String, one message at t = 0), so that the
MCAP file alone says how to reproduce the run. Every topic records its offered QoS
profiles and its type hash, as rosbag2's own writer does.

Modules, split as rosbags splits its own: ``writer`` (BagWriter, the storages), ``contents``
(what a bag holds, as read: the reader and the recovery both fill it), ``reader`` (read_bag),
``recovery`` (killed recordings), ``export`` (info, state rows, CSV), ``scenario`` (the embedded
scenario), ``metadata`` (metadata.yaml, QoS), ``types`` (message definitions, typestore, fields),
``topics`` (what a suite bag carries).
"""
from .export import export_csv, info, message_columns, state_rows
from .contents import BagContents, accepted_release
from .metadata import CUSTOM_RUN, CUSTOM_SCENARIO, CUSTOM_VERSION, qos_profile_dict
from .reader import read_bag
from .recovery import recover_mcap, recover_sqlite3
from .scenario import scenario_of, scenario_yaml_text
from .topics import SCENARIO_TOPIC, SUITE_TOPICS
from .types import MSG_PACKAGE, suite_message_definitions, typestore
from .writer import STORAGES, BagWriter, check_output_location, expected_bag_bytes, zero_padded_cdr

__all__ = ["BagContents", "BagWriter", "CUSTOM_RUN", "CUSTOM_SCENARIO", "CUSTOM_VERSION", "MSG_PACKAGE",
           "SCENARIO_TOPIC", "STORAGES", "SUITE_TOPICS", "accepted_release", "check_output_location",
           "expected_bag_bytes", "export_csv", "info", "message_columns", "qos_profile_dict", "read_bag",
           "recover_mcap", "recover_sqlite3", "scenario_of", "scenario_yaml_text", "state_rows",
           "suite_message_definitions", "typestore"]
