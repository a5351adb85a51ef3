"""The suite's message types as a bag sees them: .msg texts, a rosbags typestore, and the
field list of a message taken from its definition (never a hard-coded list)."""
from __future__ import annotations

import dataclasses

from ..core.msgdefs import MSG_PACKAGE, msg_dirs as _msg_dirs  # noqa: F401  (where the .msg files are: one place)

_SEPARATOR = "=" * 80 + "\n"


def suite_message_definitions() -> dict:
    """{type name: .msg text} of the suite's own messages."""
    for d in _msg_dirs():
        files = sorted(d.glob("*.msg"))
        if files:
            return {f"{MSG_PACKAGE}/msg/{f.stem}": f.read_text() for f in files}
    raise FileNotFoundError(f"no {MSG_PACKAGE} .msg files found")


_DEFAULT = []


def typestore(extra_definitions: dict | None = None):
    """A ROS 2 Jazzy typestore with the suite's types registered; ``extra_definitions``
    ({type: .msg text}, e.g. those a bag carries) take the place of the installed ones.
    Without them the one store of the process (parsing the definitions cost every recording
    50-70 ms CPU; the writers and readers only read from it)."""
    if not extra_definitions:
        if not _DEFAULT:
            _DEFAULT.append(_typestore(None))
        return _DEFAULT[0]
    return _typestore(extra_definitions)


def _typestore(extra_definitions: dict | None):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    try:
        defs = suite_message_definitions()
    except FileNotFoundError:
        if not extra_definitions:
            raise
        defs = {}
    defs.update(extra_definitions or {})
    add = {}
    for name, text in defs.items():
        add.update(get_types_from_msg(text, name))
    store.register(add)
    return store


def definition_and_hash(store, msgtype: str) -> tuple:
    """(ros2msg definition text with its dependencies, RIHS01 type hash), as rosbag2 records them."""
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return text, store.hash_rihs01(msgtype)


def service_schemas(srvtype: str) -> tuple:
    """The ros2msg definitions (with their dependencies) of a suite service's request and response
    (``tether_capture_msgs/srv/StepSimulation``): ((name, text), (name, text))."""
    from ..core.msgdefs import service_definition
    request, response = service_definition(srvtype.rsplit("/", 1)[-1])
    names = (srvtype + "_Request", srvtype + "_Response")
    as_msg = [n.replace("/srv/", "/msg/") for n in names]     # how rosbags registers a type
    store = typestore(dict(zip(as_msg, (request, response))))
    return tuple((n, store.generate_msgdef(m, ros_version=2)[0]) for n, m in zip(names, as_msg))


def split_msgdef(msgtype: str, text: str) -> dict:
    """A ros2msg definition with its dependencies (separated by ===, 'MSG: pkg/Name' headers):
    {type name: .msg text} of the suite's own types in it."""
    out = {}
    parts = text.split(_SEPARATOR)
    out[msgtype] = parts[0]
    for part in parts[1:]:
        header, _, body = part.partition("\n")
        if header.startswith("MSG: "):
            name = header[5:].strip()
            if "/msg/" not in name:
                pkg, _, short = name.partition("/")
                name = f"{pkg}/msg/{short}"
            if name.startswith(MSG_PACKAGE + "/"):
                out[name] = body
    return out


def flatten(msg, prefix: str = "", row: dict | None = None) -> dict:
    """A message as one flat row, its fields in the order of its definition, nested messages as
    ``outer_inner`` columns: rosbags' objects (built from the definition a bag carries) and rclpy's
    (generated from the installed .msg) alike. A std_msgs/Header becomes ``sim_time_s`` (the stamp
    is the simulation time), booleans become 0/1, fixed and bounded arrays ``name_0, name_1, ...``."""
    row = {} if row is None else row
    for name in _field_names(msg):
        value = getattr(msg, name)
        key = prefix + name
        if _is_header(value):
            row[prefix + "sim_time_s"] = value.stamp.sec + value.stamp.nanosec * 1e-9
        elif _field_names(value):
            flatten(value, key + "_", row)
        elif isinstance(value, bool):
            row[key] = int(value)
        elif isinstance(value, (str, bytes, int, float)):
            row[key] = value
        else:   # an array (numpy or list)
            for i, v in enumerate(list(value)):
                if _field_names(v):
                    flatten(v, f"{key}_{i}_", row)
                else:
                    row[f"{key}_{i}"] = int(v) if isinstance(v, bool) else v
    return row


def _field_names(value) -> tuple:
    fields = getattr(value, "get_fields_and_field_types", None)   # rclpy's generated classes
    if fields is not None:
        return tuple(fields())
    if hasattr(value, "__msgtype__") and dataclasses.is_dataclass(value):   # rosbags' classes
        # constants and __msgtype__ are class variables, annotated as text ("ClassVar[int]")
        return tuple(f.name for f in dataclasses.fields(value)
                     if not f.name.startswith("__") and "ClassVar" not in str(f.type))
    return ()


def _is_header(value) -> bool:
    t = getattr(value, "__msgtype__", None) or type(value).__module__ + "." + type(value).__name__
    return t in ("std_msgs/msg/Header", "std_msgs.msg._header.Header")
