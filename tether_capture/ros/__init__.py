"""The ROS 2 node suite: thin adapters between topics and the core.

Import ``tether_capture.ros.environment`` (done by every module here) before rclpy
so that a venv install works without sourcing a ROS setup file.
"""
