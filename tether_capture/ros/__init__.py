"""The ROS 2 node suite: thin adapters between topics and the core, in three sub-layers.

- transport (the modules here): ``environment`` (import it before rclpy, as every module here
  does, so that a venv install works without sourcing a ROS setup file), ``qos`` (the topic
  table's QoS profiles and graph queries), ``wire`` and ``convert`` (messages as CDR bytes, core
  states as messages), ``guards`` (every topic input, the in-process links), ``raw_tap`` (raw
  readers and recording at the publisher), ``parameters``, ``executable`` (a node's main());
- ``sim_control/`` (the simulation-control services) and ``nodes/`` (one node per file);
- the suite (the modules here that compose nodes): ``bringup`` (the suite in one process),
  ``recorder_process``, ``bag_player``, ``foxglove_bridge``.

test/core/test_architecture.py checks that imports run only down this order.
"""
