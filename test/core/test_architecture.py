"""One source of truth for each idea: checked on the code itself, and by using it."""
import ast
import io
import math
import re
import tokenize
from pathlib import Path

import pytest
import yaml

from suite_helpers import copied_package, run_copied
from tether_capture import data
from tether_capture.core import stepper
from tether_capture.core.capture import DESIGN_MARGIN_ECCENTRICITY, run_captured

ROOT = Path(__file__).resolve().parents[1]
while not (ROOT / "setup.py").is_file():   # the test may live in a subfolder of test/
    ROOT = ROOT.parent
PACKAGE = ROOT / "tether_capture"


def _numbers(path: Path):
    """The numeric literals of a source file (comments and strings left out)."""
    for tok in tokenize.generate_tokens(io.StringIO(path.read_text()).readline):
        if tok.type == tokenize.NUMBER:
            yield ast.literal_eval(tok.string)


def test_the_design_margin_is_written_only_in_core_capture():
    capture = PACKAGE / "core" / "capture.py"
    hits = [str(p.relative_to(ROOT)) for p in PACKAGE.rglob("*.py") if p != capture
            and DESIGN_MARGIN_ECCENTRICITY in set(_numbers(p))]
    assert not hits, f"0.995 typed as a number (use core/capture.py): {hits}"


def test_the_parameter_vector_layout_is_read_and_written_only_in_kernels():
    """The P_* indices of kernels.py's parameter vector appear nowhere else in the
    package; everyone goes through build_params, the setters and the named accessors."""
    kernels = PACKAGE / "core" / "kernels.py"
    layout = set(re.findall(r"^(P_[A-Z0-9_]+) = ", kernels.read_text(), re.M))
    assert {"P_MU", "P_LENGTH", "P_REST_LENGTH"} <= layout
    hits = sorted(f"{p.relative_to(ROOT)}: {name}" for p in PACKAGE.rglob("*.py") if p != kernels
                  for name in set(re.findall(r"\b(P_[A-Z0-9_]+)\b", p.read_text())) & layout)
    assert not hits, hits


def test_a_flyby_of_the_paper_is_built_in_one_function():
    """data.paper_flyby is the builder; the core's own constructor appears outside the core only
    there and in the Monte Carlo sample (built from dispersed values, not from the paper's case)."""
    allowed = {PACKAGE / "data.py", PACKAGE / "analysis" / "montecarlo" / "dispersions.py"}
    users = {p for p in PACKAGE.rglob("*.py") if "core" not in p.relative_to(PACKAGE).parts
             and "Flyby.hyperbolic(" in p.read_text()}
    assert users <= allowed, sorted(str(p.relative_to(ROOT)) for p in users - allowed)
    helpers = (ROOT / "test" / "suite_helpers.py").read_text() + (ROOT / "test" / "conftest.py").read_text()
    assert "Flyby.hyperbolic(" not in helpers and "data.paper_flyby(" in helpers


def test_tests_import_shared_helpers_from_one_module_not_conftest():
    offenders = [p.name for p in (ROOT / "test").rglob("*.py")
                 if re.search(r"^\s*(from conftest import|import conftest)", p.read_text(), re.M)]
    assert not offenders, offenders


def test_the_paper_flyby_matches_its_parts():
    """The builder's flyby is Table 1's system on Table 2's arrival (config/*.yaml), as given."""
    fb = data.paper_flyby("mars", math.radians(25.0), math.radians(0.4), tether_mass=151.5)
    ps = data.paper_system()
    raw = {k: float(v) for k, v in   # PyYAML reads 6.5e6 as text (YAML 1.1)
           yaml.safe_load((ROOT / "config" / "planets.yaml").read_text())["planets"]["mars"].items()}
    e = raw["periapsis_radius_m"] * raw["v_inf_m_s"] ** 2 / raw["mu_m3_s2"] + 1.0   # eq (35)
    assert fb.conic.mu == raw["mu_m3_s2"] and fb.conic.periapsis_radius == raw["periapsis_radius_m"]
    assert fb.conic.eccentricity == pytest.approx(e, rel=1e-14)
    assert fb.system.main_mass == ps.main_mass and fb.system.tether_mass == 151.5
    assert fb.system.length == ps.length
    assert fb.initial.theta == pytest.approx(math.radians(25.0))
    # the asymptote margin: f0 = margin - acos(-1/e), to -f0
    assert fb.f_end == -fb.f_start
    assert fb.f_start == pytest.approx(ps.asymptote_margin_rad - math.acos(-1.0 / e), rel=1e-12)


@pytest.mark.slow      # about 30 s idle: the suite kept under CI's 10 minutes
def test_a_planet_added_to_the_yaml_alone_works_everywhere(tmp_path, monkeypatch):
    """config/planets.yaml is the only planet list: a new planet (a copy of Venus 20 % farther from
    the Sun) is known to the builder, the Hill radius and the length sweep of maps.py."""
    from tether_capture.analysis import maps

    cfg = tmp_path / "config"
    cfg.mkdir()
    (cfg / "system.yaml").write_text((ROOT / "config" / "system.yaml").read_text())
    raw = yaml.safe_load((ROOT / "config" / "planets.yaml").read_text())
    vulcan = dict(raw["planets"]["venus"], semi_major_axis_m=1.2 * float(raw["planets"]["venus"]["semi_major_axis_m"]))
    raw["planets"]["vulcan"] = vulcan
    (cfg / "planets.yaml").write_text(yaml.safe_dump(raw))
    for cached in (data._planet_table, data._heliocentric_table, data.paper_system):
        cached.cache_clear()
    monkeypatch.setattr(data, "config_dir", lambda: cfg)
    try:
        assert data.planet_names()[-1] == "vulcan" and data.PLANETS == data.planet_names()
        # the Hill radius scales with the semi-major axis
        assert data.hill_radius("vulcan") == pytest.approx(1.2 * data.hill_radius("venus"), rel=1e-12)
        assert data.paper_flyby("vulcan", math.radians(95), math.radians(0.16)).conic == data.arrival("venus").conic
        res = maps.sweep_length(["venus", "vulcan"], [100.0], tmp_path / "sweep", workers=1,
                                grid_kw={"theta_step_deg": 90.0, "rate_step_deg_s": 0.2, "rate_max_deg_s": 0.2})
        found = {r["planet"]: r for r in res["rows"]}
        assert set(found) == {"venus", "vulcan"}
        # the same arrival and system: the same optimum on the same grid
        assert found["vulcan"]["tether_mass_kg"] == pytest.approx(found["venus"]["tether_mass_kg"], rel=1e-12)
        assert Path(res["figure"]).is_file()
    finally:
        for cached in (data._planet_table, data._heliocentric_table, data.paper_system):
            cached.cache_clear()


def test_fault_codes_are_the_message_definitions():
    """core/stepper.py's FAULT_* are TetherState's constants (read from the .msg file), equal to the
    generated message class's, and not typed in the stepper."""
    from tether_capture.ros import environment  # noqa: F401
    from tether_capture_msgs.msg import TetherState

    names = [n for n in dir(TetherState) if n.startswith("FAULT_")]
    assert len(names) >= 6
    for n in names:
        assert getattr(stepper, n) == getattr(TetherState, n), n
        assert stepper.FAULT_NAMES[getattr(TetherState, n)] == n
    source = (PACKAGE / "core" / "stepper.py").read_text()
    assert not re.search(r"^FAULT_\w+\s*=\s*\d", source, re.M)


def test_the_topic_table_is_what_the_recorder_records_and_a_bag_holds():
    from tether_capture.bag import topics as bag_topics
    from tether_capture.ros import qos, raw_tap

    assert [t[0] for t in raw_tap.SUITE_TOPICS] == [t.name for t in qos.TOPICS]
    for (name, cls, reader, writer, _stamp_at), topic in zip(raw_tap.SUITE_TOPICS, qos.TOPICS):
        pkg, _, typename = topic.type.split("/")
        assert cls.__name__ == typename and cls.__module__.startswith(pkg)
        assert reader is getattr(qos, topic.reader_qos) and writer is getattr(qos, topic.writer_qos)
    assert set(qos.RECORDED_TYPES) == {"/" + t.name.lstrip("/") for t in qos.TOPICS}
    assert bag_topics.SUITE_TOPICS == qos.RECORDED_TYPES


def test_the_topic_table_of_the_interfaces_page_is_the_topic_table():
    from tether_capture.ros import qos
    text = (PACKAGE.parent / "docs" / "interfaces.md").read_text()
    section = text.split("## Topics", 1)[1].split("\n## ", 1)[0]
    rows = set(re.findall(r"^\| `([^`]+)` \| `([^`/]+)/([^`]+)` \|", section, re.M))
    assert rows == {(t.name, *t.type.split("/msg/")) for t in qos.TOPICS}


def test_a_run_is_captured_by_the_one_rule():
    assert run_captured(0.99, DESIGN_MARGIN_ECCENTRICITY)
    assert not run_captured(None)                       # never released
    assert not run_captured(0.99, fault=stepper.FAULT_SLACK_TETHER)
    assert not run_captured(DESIGN_MARGIN_ECCENTRICITY)  # the margin is strict: e2 < 0.995
    assert run_captured(0.9989, 0.999) and not run_captured(0.9991, 0.999)


# --- the import structure, drawn from the code -------------------------------------------------
# The layers of docs/architecture.md's picture, lowest first: a module imports only from its own
# layer and the ones below. "x.*" places the package x and everything in it, "x" the module x
# alone (the most specific entry wins); every module must have a place, so that a new one is put
# in the picture on purpose.
LAYERS = (
    ("names", ("tether_capture", "tether_capture.integrators", "tether_capture.topics")),
    ("core", ("tether_capture.core.*",)),
    ("data", ("tether_capture.data", "tether_capture.outputs")),
    ("scenario", ("tether_capture.scenario",)),
    ("runs and bags", ("tether_capture.lockstep", "tether_capture.incore", "tether_capture.bag.*")),
    ("ros transport", ("tether_capture.ros",) + tuple(f"tether_capture.ros.{m}" for m in (
        "environment", "qos", "wire", "convert", "guards", "raw_tap", "parameters", "executable"))),
    ("ros simulation control", ("tether_capture.ros.sim_control.*",)),
    ("ros nodes", ("tether_capture.ros.nodes.*",)),
    ("ros suite", tuple(f"tether_capture.ros.{m}" for m in (
        "bringup", "recorder_process", "bag_player", "foxglove_bridge"))),
    ("replay and analyses", ("tether_capture.replay", "tether_capture.analysis.*")),
    ("command line", ("tether_capture.cli.*",)),
    ("tools", ("tether_capture.tools.*", "tether_capture.warmup")),
)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _package_imports() -> dict:
    """module -> the package's modules it imports: every ``import`` and ``from ... import``, at
    module level or inside a function (``from . import x`` is module x when there is one)."""
    files = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                module = node.module or ""
                if node.level:
                    module = ".".join(base[:len(base) - node.level + 1] + ([module] if module else []))
                for a in node.names:
                    found.add(f"{module}.{a.name}" if f"{module}.{a.name}" in files else module)
        graph[name] = {m for m in found if m in files and m != name}
    return graph


def _layer(module: str):
    """The index in LAYERS of ``module``'s most specific entry, or None."""
    places = [(len(entry), i) for i, (_, entries) in enumerate(LAYERS) for entry in entries
              if module == entry.removesuffix(".*") or (entry.endswith(".*") and module.startswith(entry[:-1]))]
    return max(places)[1] if places else None


def test_the_package_has_no_import_circle():
    graph = _package_imports()
    assert len(graph) > 80 and "tether_capture.ros.bringup" in graph["tether_capture.cli.run"] | {
        m for d in graph["tether_capture.cli.run"] for m in graph[d]}, "the graph is not the package's"
    # Tarjan's strongly connected components: a component of more than one module is a circle
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, circles


def test_no_import_runs_up_a_layer():
    graph = _package_imports()
    unplaced = sorted(m for m in graph if _layer(m) is None)
    assert not unplaced, f"modules without a layer (add them to LAYERS and the picture): {unplaced}"
    upward = sorted(f"{a} ({LAYERS[_layer(a)][0]}) -> {b} ({LAYERS[_layer(b)][0]})"
                    for a, deps in graph.items() for b in deps if _layer(b) > _layer(a))
    assert not upward, upward


def test_the_import_check_sees_a_circle_and_an_upward_import(tmp_path, monkeypatch):
    """The two checks above fail on a copy of the package given a circle and an upward import."""
    copy = copied_package(tmp_path) / "tether_capture"
    (copy / "core" / "errors.py").write_text((copy / "core" / "errors.py").read_text()
                                             + "\n\ndef _late():\n    from ..ros import bringup  # noqa\n")
    (copy / "bag" / "topics.py").write_text((copy / "bag" / "topics.py").read_text() + "\nfrom . import reader  # noqa\n")
    monkeypatch.setitem(globals(), "PACKAGE", copy)
    with pytest.raises(AssertionError, match="bag.reader"):
        test_the_package_has_no_import_circle()
    with pytest.raises(AssertionError, match=r"core.errors \(core\) -> tether_capture.ros.bringup"):
        test_no_import_runs_up_a_layer()


# --- one schema: every range and every choice in core/schema.py ---------------------------------------
SCHEMA_FILE = PACKAGE / "core" / "schema.py"
_RANGE_CALLS = {"in_range", "at_least", "F", "Entry"}


def _choice_sets():
    """The choice tuples of core/schema.py (and the integrators' names), as sets of strings."""
    from tether_capture.core import schema
    sets = [set(schema.INTEGRATORS)]
    for value in vars(schema).values():
        if isinstance(value, tuple) and len(value) > 1 and all(isinstance(v, str) for v in value):
            sets.append(set(value))
    return sets


def _is_number(node) -> bool:
    if isinstance(node, ast.UnaryOp):
        node = node.operand
    return isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool)


def _schema_offences(path: Path, choice_sets) -> list:
    """Range checks with a number typed as a bound, and tuples, lists or sets of a choice's names,
    in one source file."""
    hits = []
    where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", None)
            bounds = node.args[2:] + [k.value for k in node.keywords if k.arg in ("low", "high")]
            if name in _RANGE_CALLS and any(_is_number(b) for b in bounds):
                hits.append(f"{where}:{node.lineno}: {ast.unparse(node)[:80]}")
        elif isinstance(node, (ast.Tuple, ast.List, ast.Set)) and len(node.elts) > 1:
            words = [e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]
            if len(words) == len(node.elts) and any(set(words) <= s for s in choice_sets):
                hits.append(f"{where}:{node.lineno}: {ast.unparse(node)[:80]}")
    return hits


def test_the_scan_finds_a_range_or_a_choice_typed_outside_the_schema(tmp_path):
    """The scan below finds what it is meant to find (a scan that finds nothing proves nothing)."""
    bad = tmp_path / "bad.py"
    bad.write_text("from tether_capture.core import errors\n"
                   "errors.in_range('step_s', 1.0, 0.0, 3600.0, low_open=True)\n"
                   "GRAVITY = ('second-order', 'exact')\n"
                   "ok = errors.in_range('x', 1.0, LOW, HIGH)\n"
                   "WORDS = ('exact', 'pause')\n")
    hits = _schema_offences(bad, _choice_sets())
    assert len(hits) == 2 and "bad.py:2:" in hits[0] and "bad.py:3:" in hits[1], hits


def test_every_range_and_choice_is_written_only_in_the_schema():
    """No range check with a number typed as its bound and no tuple of a choice's names outside
    core/schema.py: the command line, scenario files, control cases, dispersion files, the core's
    and the analyses' arguments all check through its entries (a computed bound, such as the
    planet's surface or a flyby's asymptote, is not a typed one)."""
    sets = _choice_sets()
    assert {"second-order", "exact"} in sets and {"bound", "margin", "stable", "survives"} in sets
    hits = [h for p in sorted(PACKAGE.rglob("*.py")) if p != SCHEMA_FILE for h in _schema_offences(p, sets)]
    assert not hits, "\n".join(hits)


def test_the_command_line_and_the_files_refuse_a_value_by_the_same_entry():
    """One entry, one range: theta0_deg out of range is refused with the same range by a scenario
    file, a control case file and the command line's view."""
    from tether_capture.analysis.control import case_from_dict
    from tether_capture.cli._common import check_option_range
    from tether_capture.core import InputError, schema
    from tether_capture.scenario import scenario_from_dict

    messages = []
    for refuse in (lambda: scenario_from_dict({"planet": "venus", "theta0_deg": 400.0}),
                   lambda: case_from_dict({"planet": "venus", "tether_length_m": 1e5, "tether_line_density_kg_m": 1e-3,
                                           "theta0_deg": 400.0, "nodes": 4}),
                   lambda: check_option_range(("simulate",), "theta0_deg", float, 400.0)):
        with pytest.raises(InputError) as exc:
            refuse()
        messages.append(str(exc.value))
    assert all(m.startswith("theta0_deg = 400.0 is invalid: allowed [-360, 360]") for m in messages), messages
    assert schema.SCENARIO["theta0_deg"].range_text() == "[-360, 360]"


# --- TetherState described once: its .msg file ------------------------------------------------------------
def _tether_state_fields() -> list:
    from tether_capture.core import msgdefs
    return [name for _, name in msgdefs.fields("TetherState")]


def test_no_tether_state_field_list_outside_the_msg_file():
    """ros/wire.py's CDR layout, ros/convert.py's field copying, core/stepper.StepState and the bag
    code take TetherState's fields from the .msg file: none of them names half of its fields in one
    place (the steppers' ``StepState(...)`` calls are where the core fills the fields, not a list)."""
    fields = set(_tether_state_fields())
    assert len(fields) > 20
    files = [PACKAGE / "ros" / "wire.py", PACKAGE / "ros" / "convert.py", PACKAGE / "core" / "stepper.py",
             *sorted((PACKAGE / "bag").glob("*.py"))]
    hits = []
    for path in files:
        for top in ast.parse(path.read_text()).body:
            if isinstance(top, ast.ClassDef) and top.name.endswith("Stepper"):
                continue
            named = set()
            for node in ast.walk(top):
                if isinstance(node, ast.Attribute):
                    named.add(node.attr)
                elif isinstance(node, ast.keyword) and node.arg:
                    named.add(node.arg)
                elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                    named.add(node.target.id)
                elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                    named.update(node.value.split())
            if len(named & fields) >= len(fields) // 2:
                hits.append(f"{path.relative_to(ROOT)}:{top.lineno}: {sorted(named & fields)[:6]}...")
    assert not hits, hits
    from tether_capture.core.stepper import StepState
    import dataclasses
    names = [f.name for f in dataclasses.fields(StepState)]
    assert names[:2] == ["sim_time", "step"] and "tension_controlled" in names and "length_mode" not in names


_NEW_FIELD = "float64 length_excess            # m, l - L (a field added to the copy)\n"


@pytest.mark.slow      # a subprocess that loads the core and writes and reads a bag: about 20 s idle
def test_a_field_added_to_the_msg_and_filled_by_the_core_reaches_the_bag_export(tmp_path):
    """docs/extending.md's "a message field": on a copy of the package, a float64 added to
    TetherState.msg and filled where the core makes its states (core/stepper.py, core/exact_stepper.py):
    three files. The stepper's states carry it, ros/wire.py writes it into the CDR bytes, a bag
    records them (bag/writer.py, with the copy's definition) and ``bag export`` puts it in
    tether_state.csv, with no edit to wire.py, convert.py or bag/. The copy's .msg files stand for the
    rebuilt interface package (building it is a colcon/pip build of minutes), so the rclpy message
    classes are not used: the path is the one the lockstep suite takes (the dynamics node publishes
    wire.py's bytes, the recorder writes them)."""
    copy = copied_package(tmp_path)
    msg = copy / "msg_defs" / "tether_capture_msgs" / "msg" / "TetherState.msg"
    text = msg.read_text()
    assert "\nbool finished" in text
    msg.write_text(text.replace("\nbool finished", "\n" + _NEW_FIELD + "bool finished"))
    edits = {"stepper.py": "length_excess=float(s[K.S_LENGTH]) - float(K.nominal_length(self.p)),",
             "exact_stepper.py": "length_excess=length - self.flyby.system.length,"}
    for name, kwarg in edits.items():
        f = copy / "tether_capture" / "core" / name
        src = f.read_text()
        assert src.count("return StepState(\n") == 1, name
        f.write_text(src.replace("return StepState(\n", "return StepState(\n            " + kwarg + "\n"))
    changed = sorted(str(p.relative_to(copy)) for p in copy.rglob("*") if p.is_file() and p.suffix in (".py", ".msg", ".yaml")
                     and p.read_bytes() != (ROOT / p.relative_to(copy)).read_bytes())
    assert changed == ["msg_defs/tether_capture_msgs/msg/TetherState.msg", "tether_capture/core/exact_stepper.py",
                       "tether_capture/core/stepper.py"]
    probe = f"""
import csv, json, math, sys
from pathlib import Path
from tether_capture.core import msgdefs
msgdefs.msg_dirs = lambda: iter([Path({str(msg.parent)!r})])   # the copy's .msg files: read before any use
from tether_capture.bag.export import export_csv
from tether_capture.bag.writer import BagWriter
from tether_capture.ros import wire
from tether_capture.scenario import make_stepper, scenario_from_dict

rows = {{}}
for gravity, controller in (("second-order", True), ("exact", False)):
    stepper = make_stepper(scenario_from_dict({{"planet": "venus", "theta0_deg": 95.0, "theta_rate0_deg_s": 0.16,
                                                "step_s": 600.0, "gravity": gravity, "controller": controller}}))
    bag = Path({str(tmp_path)!r}) / ("bag_" + gravity)
    w = BagWriter(bag, scenario_yaml="")
    s = stepper.state()
    for _ in range(4):
        w.write("/tether_state", int(s.sim_time * 1e9), wire.state_bytes(s))
        s = stepper.advance()
    w.close()
    out = [p for p in export_csv(bag, bag.parent / ("csv_" + gravity)) if p.endswith("tether_state.csv")]
    rows[gravity] = list(csv.DictReader(open(out[0])))
print(json.dumps(rows))
"""
    proc = run_copied(copy, ["-c", probe], timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import json
    rows = json.loads(proc.stdout.strip().splitlines()[-1])
    for gravity, table in rows.items():
        assert len(table) == 4, gravity
        for r in table:
            # the core's l - L, through the CDR bytes, the bag and the export
            excess = float(r["length"]) - float(r["nominal_length"])
            assert float(r["length_excess"]) == pytest.approx(excess, abs=1e-9 * float(r["nominal_length"])), r
        assert list(table[0]).index("length_excess") == list(table[0]).index("rejected_commands") + 1
    # the controlled tether (the tension held at its first value) leaves L; the rigid one does not
    assert max(abs(float(r["length_excess"])) for r in rows["second-order"]) > 1.0
    assert all(float(r["length_excess"]) == 0.0 for r in rows["exact"])
