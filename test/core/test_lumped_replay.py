"""A commanded-length profile replayed through the lumped-mass chain (core.lumped.replay_lumped)."""
import math

import numpy as np
import pytest

from tether_capture import data
from tether_capture.analysis import control as C
from tether_capture.core.capture import judge
from tether_capture.core.elastic import Elasticity
from tether_capture.core.lumped import replay_lumped, replay_validity, simulate_lumped

CASES = data.config_dir() / "control"


@pytest.fixture(scope="module")
def material():
    return data.paper_system().material


def test_a_constant_profile_replays_as_the_fixed_chain(material):
    """Nodes all 1: the rigid length stays L, so the deployer pays nothing out and the replay is the
    chain of fixed rest length from the same start."""
    case = C.load_case(CASES / "table4_case1.yaml")
    fb = case.flyby()
    r = replay_lumped(fb, material, Elasticity(), 2)
    fixed = simulate_lumped(fb, material, Elasticity(), 2, tether_mass=fb.system.tether_mass)
    assert r.e2_min == pytest.approx(fixed.e2_min, abs=1e-9)
    assert r.tension_max == pytest.approx(fixed.tension_max, rel=1e-6)
    assert r.f_slack is None and r.tension_min > 0.0


def test_paying_out_faster_than_the_tether_falls_slackens_the_chain(material):
    """Table 4 case 2's tether hangs at rest at 2.3 N of tide: a profile that pays out 30 % over the
    first node span (45 km in some 400 s) needs the rigid model to push (its control tension < 0),
    which a tether cannot; the chain goes slack and the one verdict says so."""
    case = C.load_case(CASES / "table4_case2.yaml")
    nodes = np.full(case["nodes"], 1.3)
    nodes[0] = 1.0
    ev = C.evaluate(case, nodes)
    assert ev.tension_min < 0.0
    fb = case.flyby(nodes)
    r = replay_lumped(fb, material, Elasticity(), 2)
    assert r.f_slack is not None and r.tension_min < 0.0
    v = judge("margin", r.e2_min, replay_validity(r, fb, data.heliocentric("venus")))
    assert not v.captured and v.condition == "slack" and v.reason.startswith("invalid: slack at f = ")
    assert math.degrees(r.f_slack) < math.degrees(fb.nodes()[0][1])          # within the first node span
