"""One source of truth for each idea: checked on the code itself, and by using it."""
import ast
import io
import math
import re
import tokenize
from pathlib import Path

import pytest
import yaml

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
