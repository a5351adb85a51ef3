"""The tests' shared helpers (the one module: tests import from here, never from conftest):
the paper's flyby and Table 3, the scenario files, probe nodes and fake controllers."""
import math
from pathlib import Path

import pytest

from tether_capture.ros import environment  # noqa: F401
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from tether_capture_msgs.msg import LengthCommand, TensionCommand, TetherState

from tether_capture import data
from tether_capture.analysis.report import TABLE3  # noqa: F401  (the paper's Table 3, kept once)
from tether_capture.ros import qos
from tether_capture.scenario import SCHEMA, load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "config" / "scenarios"


def paper_flyby(planet, theta0_deg, rate_deg_s, length_m=None, tether_mass=0.0, phi0_deg=0.0,
                phi_rate_deg_s=0.0, control=None):
    """data.paper_flyby with the angles in degrees as the paper's tables give them."""
    return data.paper_flyby(planet, *map(math.radians, (theta0_deg, rate_deg_s, phi0_deg, phi_rate_deg_s)),
                            length=length_m, tether_mass=tether_mass, control=control)


# The lockstep's wait for an answer in the tests (the schema's upper limit, s): test/conftest.py makes
# it the default in the test process; PATIENT_ARGS give it to a run started as another process.
PATIENT_TIMEOUT_S = SCHEMA["command_timeout_s"].high
PATIENT_ARGS = ("--ros-args", "-p", f"command_timeout_s:={PATIENT_TIMEOUT_S!r}")

VENUS_SIZED_MT = 37.124   # the rigid sizing's tether at the Venus optimum, kg (Table 3: 37.1)


@pytest.fixture(scope="module")
def venus():
    """The Venus optimum of Table 3 with its sized tether (the elastic tests' flyby)."""
    return paper_flyby("venus", 95, 0.16, tether_mass=VENUS_SIZED_MT)


@pytest.fixture(scope="module")
def material():
    return data.paper_system().material


def scenario(name, **changes):
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    return s.with_values(**changes) if changes else s


class Probe(Node):
    """Records every TetherState (raw bytes and decoded) and every /clock tick."""

    def __init__(self, context, use_sim_time=False):
        super().__init__("test_probe", context=context,
                         parameter_overrides=[Parameter("use_sim_time", value=use_sim_time)])
        self.raw = []
        self.clock = []
        self.sim_now_at_state = []
        self.states = []
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_raw, qos.STREAM, raw=True)
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_state, qos.STREAM)
        self.create_subscription(Clock, qos.TOPIC_CLOCK, self.on_clock, qos.CLOCK)

    def on_raw(self, data):
        self.raw.append(bytes(data))

    def on_state(self, msg):
        self.states.append(msg)
        self.sim_now_at_state.append(self.get_clock().now().nanoseconds)

    def on_clock(self, msg):
        self.clock.append(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)


class ScriptedController(Node):
    """Answers each state with the eq-43 law from the message fields, or with scripted values.

    ``script(step)`` returns None (answer with the law), "silent" (do not answer) or a
    tension value to send as it is.
    """

    def __init__(self, context, k1, k2, script=lambda step: None):
        super().__init__("scripted_controller", context=context)
        self.k1, self.k2, self.script = k1, k2, script
        self.lengths = {}
        self.states = {}
        self.pub = self.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM)
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_state, qos.STREAM)
        self.create_subscription(LengthCommand, qos.TOPIC_LENGTH, self.on_length, qos.STREAM)

    def on_state(self, m):
        if m.released or m.finished:
            return
        self.states[m.step] = m
        self._go(m.step)

    def on_length(self, m):
        self.lengths[m.step] = m.length
        self._go(m.step)

    def _go(self, k):
        if k not in self.states or k not in self.lengths:
            return
        m = self.states.pop(k)
        lc = self.lengths.pop(k)
        action = self.script(k)
        if action == "silent":
            return
        if action is None:
            L = m.nominal_length
            u = self.k1 * (m.length - lc) / L + self.k2 * m.length_rate / (L * m.true_anomaly_rate)
            action = m.zero_acceleration_tension + m.tension_per_unit_u * u
        cmd = TensionCommand()
        cmd.step = k
        cmd.tension = float(action)
        self.pub.publish(cmd)


def cli_recorded_bag(path, step_s=200.0):
    """A small captured Venus run recorded through the command line (step_s 200: 56 states)."""
    from tether_capture import cli
    code = cli.main(["run", str(SCENARIOS / "table3_venus.yaml"), "--step-s", str(step_s), "--record", str(path),
                     "--no-progress"])
    assert code == 0
    return path


def copied_package(tmp_path, edits=None):
    """A copy of the package and its data (tether_capture/, config/, msg_defs/) under tmp_path with
    ``edits`` applied ({path relative to the root: new text, or a function old text -> new text});
    returns the copy's root. A change "on a copy" is made here and run with ``run_copied``: the
    installed package is untouched, and the numba cache (keyed by each module's syntax tree and
    imports) compiles again only what the edits change."""
    import shutil

    root = tmp_path / "copy"
    for top in ("tether_capture", "config", "msg_defs"):
        shutil.copytree(ROOT / top, root / top, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    for rel, change in (edits or {}).items():
        path = root / rel
        old = path.read_text() if path.exists() else ""
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(change(old) if callable(change) else change)
    return root


def run_copied(root, args, timeout=None, **kw):
    """``python args...`` with the copy at ``root`` ahead of the installed package (the
    editable install's finder comes after sys.path); returns the CompletedProcess."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""), **kw.pop("env", {}))
    return subprocess.run([sys.executable, *args], cwd=root, env=env, capture_output=True, text=True,
                          timeout=timeout, **kw)


# --- what compiles at test time (test/conftest.py fails a test that compiled unannounced) ---
COMPILED = []     # the outermost function of each compilation, in order


def record_compiles():
    """Register (once) a numba listener that appends to COMPILED."""
    from numba.core import event

    if getattr(record_compiles, "done", False):
        return

    class Recorder(event.Listener):
        depth = 0

        def on_start(self, ev):
            if self.depth == 0:
                f = ev.data["dispatcher"].py_func
                COMPILED.append(f"{f.__module__}.{f.__qualname__}")
            self.depth += 1

        def on_end(self, ev):
            self.depth -= 1

    event.register("numba:compile", Recorder())
    record_compiles.done = True
