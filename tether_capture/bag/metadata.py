"""rosbag2's metadata (metadata.yaml, version 9 as Jazzy writes it) and its QoS profile format.

A topic's offered QoS profiles are written as rosbag2 9 does: a list of mappings with the
policy names in lower case and durations as {sec, nsec} (infinite: 9223372036 s 854775807 ns);
in metadata.yaml as YAML structure, in an MCAP channel's ``offered_qos_profiles`` metadata and
in the sqlite3 ``topics`` table as that list's YAML text.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from ..core import InputError

VERSION = 9
CUSTOM_SCENARIO = "tether_capture.scenario"
CUSTOM_VERSION = "tether_capture.version"
CUSTOM_RUN = "tether_capture.run"            # JSON: how the run was composed (built-in controller, ...)
_INFINITE_NS = 2**63 - 1


def _duration(ns: int) -> dict:
    ns = min(max(int(ns), 0), _INFINITE_NS)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_profile_dict(profile) -> dict:
    """One offered profile as rosbag2 records it, from an rclpy QoSProfile (duck-typed: the bag
    package does not import rclpy). Unset durations (0) are infinite, as on the wire."""
    def dur(d):
        ns = int(getattr(d, "nanoseconds", 0) or 0)
        return _duration(_INFINITE_NS if ns == 0 else ns)
    return {"history": profile.history.name.lower(), "depth": int(profile.depth),
            "reliability": profile.reliability.name.lower(), "durability": profile.durability.name.lower(),
            "deadline": dur(profile.deadline), "lifespan": dur(profile.lifespan),
            "liveliness": profile.liveliness.name.lower(),
            "liveliness_lease_duration": dur(profile.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions)}


# the embedded scenario (one message at t = 0) is offered as a latched topic would be
SCENARIO_QOS = {"history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "transient_local",
                "deadline": _duration(_INFINITE_NS), "lifespan": _duration(_INFINITE_NS),
                "liveliness": "automatic", "liveliness_lease_duration": _duration(_INFINITE_NS),
                "avoid_ros_namespace_conventions": False}


def qos_text(profiles: list) -> str:
    """The YAML text of a list of profiles (MCAP channel metadata, sqlite3 topics table)."""
    return _dump(list(profiles)).strip() if profiles else ""


def parse_qos_text(text: str) -> list:
    """A recorded ``offered_qos_profiles`` text back as a list of mappings (empty if none)."""
    doc = yaml.safe_load(text) if text else None
    return list(doc) if isinstance(doc, list) else []


def bag_metadata(storage: str, files: list, topics: list, custom_data: dict) -> dict:
    """``rosbag2_bagfile_information``. ``topics``: dicts with name, type, qos (list of profiles),
    hash (RIHS01), count, start_ns, end_ns (None when the topic has no message)."""
    starts = [t["start_ns"] for t in topics if t["count"]]
    ends = [t["end_ns"] for t in topics if t["count"]]
    start = min(starts) if starts else 0
    duration = (max(ends) - start) if ends else 0
    count = sum(t["count"] for t in topics)
    return {"rosbag2_bagfile_information": {
        "version": VERSION,
        "storage_identifier": storage,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t["name"], "type": t["type"], "serialization_format": "cdr",
                                "offered_qos_profiles": list(t["qos"]), "type_description_hash": t["hash"]},
             "message_count": t["count"]} for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": list(files),
        "files": [{"path": f, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count} for f in files],
        "custom_data": dict(custom_data),
        "ros_distro": "jazzy",
    }}


# libyaml's emitter when PyYAML has it: closing a bag spent 0.1 s CPU in the pure-Python one
# (bench_record.py, start and end); the same documents (a long string may break its lines elsewhere)
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _dump(data) -> str:
    return yaml.dump(data, Dumper=_DUMPER, sort_keys=False, default_flow_style=False)


def dump(metadata: dict) -> str:
    return _dump(metadata)


def write_metadata_file(directory: Path, metadata: dict, information_text: str | None = None) -> None:
    """metadata.yaml, replaced atomically (a reader never sees half a file). ``information_text``:
    ``dump(metadata["rosbag2_bagfile_information"])`` when the caller has it already (the writer,
    for its storage file), nested here instead of dumped a second time."""
    import textwrap
    tmp = directory / "metadata.yaml.tmp"
    text = dump(metadata) if information_text is None else \
        "rosbag2_bagfile_information:\n" + textwrap.indent(information_text, "  ")
    tmp.write_text(text, "utf8")
    tmp.replace(directory / "metadata.yaml")


def read_metadata(path: Path) -> dict:
    """The bag's ``rosbag2_bagfile_information`` (empty for a lone storage file or a killed
    recording, which have no metadata.yaml)."""
    from ..data import read_text_file
    meta = path / "metadata.yaml" if path.is_dir() else path.parent / "metadata.yaml"
    try:
        doc = yaml.safe_load(read_text_file(meta, "bag"))
        info = doc["rosbag2_bagfile_information"]
        return info if isinstance(info, dict) else {}
    except (InputError, KeyError, TypeError, ValueError, AttributeError, yaml.YAMLError, RecursionError):
        return {}


def custom_data(path: Path) -> dict:
    """The bag's metadata.yaml custom_data (empty for a lone storage file)."""
    try:
        return dict(read_metadata(path).get("custom_data") or {})
    except (TypeError, ValueError):
        return {}
