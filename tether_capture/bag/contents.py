"""What a suite bag holds, as read: the contents, the collector that fills them, the type and
definition checks, and the release the dynamics acted on. Shared by the reader (bag/reader.py)
and the recovery of killed recordings (bag/recovery.py), which both build on it."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..core import InputError
from .topics import RELEASE_TOPIC, SCENARIO_TOPIC, SCENARIO_TYPE, STATE_TOPIC, SUITE_TOPICS
from .types import MSG_PACKAGE, split_msgdef

KEEP_TOPICS = ("/tension_command", "/length_command", RELEASE_TOPIC)


@dataclass
class BagContents:
    path: Path
    counts: dict            # topic -> message count
    duration_s: float
    scenario_yaml: str
    version: str
    states: list            # decoded TetherState messages, in order
    release: object | None  # the decoded ReleaseEvent
    messages: dict          # topic -> list of (timestamp_ns, decoded message) for the small topics
    run_options: dict       # how the run was composed (see metadata.CUSTOM_RUN)
    recovered: bool = False  # read from a recording that was killed (no metadata, no footer)
    qos: dict | None = None  # topic -> offered QoS profiles as recorded (rosbag2's mappings)


class Collector:
    """What read_bag and the recovery keep of a bag's messages, in order."""

    def __init__(self, keep_topics):
        self.states, self.messages, self.counts = [], {t: [] for t in keep_topics}, {}
        self.scenario_yaml = ""
        self.t_min = self.t_max = None

    def add(self, store, topic, msgtype, ts, raw):
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if topic == SCENARIO_TOPIC:
            if not self.scenario_yaml:
                self.scenario_yaml = store.deserialize_cdr(raw, msgtype).data
            return
        self.t_min = ts if self.t_min is None else min(self.t_min, ts)
        self.t_max = ts if self.t_max is None else max(self.t_max, ts)
        if topic == STATE_TOPIC:
            self.states.append(store.deserialize_cdr(raw, msgtype))
        elif topic in self.messages:
            self.messages[topic].append((ts, store.deserialize_cdr(raw, msgtype)))

    @property
    def duration_s(self) -> float:
        return 0.0 if self.t_min is None else (self.t_max - self.t_min) * 1e-9

    def contents(self, path, scenario_yaml, version, run_options, counts=None, qos=None) -> BagContents:
        release = accepted_release(self.states, self.messages.get(RELEASE_TOPIC, []))
        return BagContents(path, counts if counts is not None else self.counts, self.duration_s,
                           scenario_yaml or self.scenario_yaml, version, self.states, release, self.messages,
                           run_options, qos=qos)


def check_types(path, connections):
    """Each suite topic carries the suite's type (a foreign type on /tether_state is refused)."""
    for topic, msgtype in connections:
        want = SUITE_TOPICS.get(topic) or (SCENARIO_TYPE if topic == SCENARIO_TOPIC else None)
        if want is not None and msgtype != want:
            raise InputError("bag", str(path), f"{topic} of type {want} (it has {msgtype})")


def embedded_definitions(pairs) -> dict:
    """{type: .msg text} of the suite's own types in the (msgtype, definition text) pairs a bag carries."""
    defs = {}
    for msgtype, text in pairs:
        if msgtype.startswith(MSG_PACKAGE + "/") and text:
            defs.update(split_msgdef(msgtype, text))
    return defs


def accepted_release(states, events):
    """The release event the dynamics acted on, or None.

    A recorded ReleaseEvent is only a claim (anybody can publish one, forged or rejected); the
    dynamics' own states say what happened: the tether is cut after step k when state k is not
    released and state k + 1 is. The event for step k, with the payload orbit of state k, is
    the release; any other event is ignored.
    """
    by_step = {int(m.step): m for m in states}
    first = next((m for m in states if m.released), None)
    if first is None or int(first.step) - 1 not in by_step:
        return None
    before = by_step[int(first.step) - 1]
    if before.released:
        return None
    for _, ev in events:
        if int(ev.step) != int(before.step):
            continue
        a, b = float(ev.payload.eccentricity), float(before.payload.eccentricity)
        if math.isfinite(a) and abs(a - b) <= 1e-9 * max(1.0, abs(b)):
            return ev
    return None
