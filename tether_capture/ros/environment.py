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
    - FASTRTPS_DEFAULT_PROFILES_FILE (what Fast DDS 2.x reads): the suite's participant
      profile (``FASTDDS_PROFILE``), unless the user gives a profiles file of their own (that
      variable, or Fast DDS 3's FASTDDS_DEFAULT_PROFILES_FILE).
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
    if not any(os.environ.get(v) for v in PROFILE_VARIABLES):
        path = _profile_file()
        if path is not None:
            os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = path


# Fast DDS announces a participant a few times at its start and then every 3 s (its default
# lease announcement). On this localhost-only discovery a node's start was seen by the others
# only at the next periodic announcement about as often as not: each node started alone reached
# its peers' graph after 3.2-3.6 s, against 0.9-1.7 s with a 0.25-s announcement (load 14-15,
# side by side; benchmarks/bench_cross_process.py ``alone``). Four small packets a second a
# participant is the price. The lease itself (20 s) is unchanged.
FASTDDS_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="tether_capture_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
"""
PROFILE_VARIABLES = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")


def _profile_file() -> str | None:
    """``FASTDDS_PROFILE`` as a file (Fast DDS reads profiles from a file only), written once per
    content under the user's cache directory (or the temporary one); None if neither is writable."""
    import hashlib
    name = f"fastdds_profile-{hashlib.sha256(FASTDDS_PROFILE.encode()).hexdigest()[:12]}.xml"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tether_capture"
    for folder in (cache, Path(tempfile.gettempdir())):
        path = folder / name
        try:
            if not path.is_file():
                folder.mkdir(parents=True, exist_ok=True)
                tmp = folder / f".{name}.{os.getpid()}"
                tmp.write_text(FASTDDS_PROFILE)
                os.replace(tmp, path)          # atomic: a reader never sees half a file
            return str(path)
        except OSError:
            continue
    return None


prepare()
