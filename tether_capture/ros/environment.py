"""Make a pip-installed ROS 2 (ros-jazzy-* wheels) usable without sourcing anything."""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path


def prepare(domain_id: int | None = None, log_dir: str | None = None) -> None:
    """Set the environment rclpy and ament_index need; call before rclpy.init.

    - AMENT_PREFIX_PATH: the venv prefix, where the wheels put share/ and lib/
      (the wheels' bootstrapper sets LD_LIBRARY_PATH but not this).
    - ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST unless the user chose otherwise,
      so that a run talks to nothing outside this machine.
    - ROS_DOMAIN_ID: ``domain_id`` when given.
    - ROS_LOG_DIR: ``log_dir`` when given, else rclpy's default (~/.ros/log), or
      a temporary directory when the home directory is not writable.
    """
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
        os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(int(domain_id))
    if log_dir is not None:
        os.environ["ROS_LOG_DIR"] = str(log_dir)
    elif "ROS_LOG_DIR" not in os.environ and "ROS_HOME" not in os.environ:
        home = Path.home() / ".ros"
        try:
            home.mkdir(parents=True, exist_ok=True)
        except OSError:
            os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="tether_capture_roslog_")


prepare()
