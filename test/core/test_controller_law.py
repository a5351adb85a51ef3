"""A new tension law flies everywhere from its own files (docs/extending.md, "a controller law").

On a copy of the package a proportional law on the length error, T = (u0 + kp (lambda -
lambda_c)) N_u (u0 the input that holds the length, eq 15 without the tension; N_u the newtons
per unit of u), is added to core/control.py and named in core/laws.py; a scenario choosing it
(controller_law) is then flown by the node suite (in-process bringup), incore.run_in_core and the
Monte Carlo, each of which must apply that law: its formula on the recorded states, not eq (43)'s.
"""
import filecmp
import json
import math
from pathlib import Path

import pytest
import yaml

from suite_helpers import ROOT, copied_package, run_copied

T_MIN, T_MAX = 1.0, 1.0e5      # N, the scenario's clamp

LAW = '''


@njit(cache=True, inline="always")
def proportional_tension(q, f, y, p, g, lc):
    """(u0 + kp (lambda - lambda_c)) N_u: the tension that holds the length, plus kp times the error."""
    return (K.length_acceleration_free(f, y, p) + g[0] * (y[4] - lc[0])) * K.tension_scale(f, p)


class ProportionalLaw(TensionLaw):
    kernel = CompiledFunction(proportional_tension)
    PARAMETERS = ("k1",)

    def __init__(self, params, k1, tension_min, tension_max):
        super().__init__(params, tension_min, tension_max)
        self.gains = np.array([errors.positive("k1", k1)])
'''

# run in the copy: every path flies the scenario; the formula is evaluated on the states recorded
CHILD = r'''
import json, math, sys
import numpy as np
import tether_capture
from tether_capture.analysis import montecarlo as M
from tether_capture.core import kernels as K
from tether_capture.incore import run_in_core
from tether_capture.ros.bringup import run_suite
from tether_capture.scenario import commanded_length_ratio, load_scenario

path, eq43_path, kp = sys.argv[1], sys.argv[2], float(sys.argv[3])
scen = load_scenario(path)
p = scen.flyby().params()
profile = scen.length_profile()

def formula(s):
    y = np.array(s.nondimensional)
    u = K.length_acceleration_free(s.true_anomaly, y, p) + kp * (y[4] - commanded_length_ratio(profile, s.true_anomaly))
    return float(u * K.tension_scale(s.true_anomaly, p))

def flown(states):
    """(the tension held over step k, the law's formula on state k) up to the cut."""
    out = []
    for a, b in zip(states[:-1], states[1:]):
        if a.released or b.released:
            break
        out.append((b.control_tension, formula(a)))
    return out

suite = run_suite(scen, keep_states=True)
core = run_in_core(scen, keep_states=True)
eq43 = run_in_core(load_scenario(eq43_path), keep_states=True)
upto = (core.release.step if core.release is not None else core.final.step)
study = M.study_from_dict({"base": {"scenario": path}, "samples": 2, "seed": 1, "scale_study": {"samples": 0}})
rows = [M.evaluate_sample(study, i) for i in range(2)]
print(json.dumps({
    "package": tether_capture.__file__,
    "suite": flown(suite.states), "core": flown(core.states), "eq43": flown(eq43.states),
    "suite_steps": suite.steps, "core_steps": core.steps,
    "core_e2_min": min(s.payload.eccentricity for s in core.states[:upto + 1]),
    "core_tcm_max": max(s.tension_cm for s in core.states[:upto + 1]),
    "eq43_e2_min": min(s.payload.eccentricity for s in eq43.states[:upto + 1]),
    "rows": [{k: r[k] for k in ("e2_min", "tension_max_n", "outcome")} for r in rows],
}))
'''


def _changed(a: Path, b: Path) -> list:
    """The files of tree ``b`` that differ from (or are not in) tree ``a``, relative paths."""
    out = []
    for p in sorted(b.rglob("*.py")):
        rel = p.relative_to(b)
        if not (a / rel).is_file() or not filecmp.cmp(a / rel, p, shallow=False):
            out.append(str(rel))
    return out


@pytest.mark.slow   # a copy of the package compiles the law and the loop it is passed to (about 30 s idle)
def test_a_proportional_law_added_in_two_files_flies_in_the_suite_in_core_and_monte_carlo(tmp_path):
    root = copied_package(tmp_path)
    pkg = root / "tether_capture"
    with open(pkg / "core" / "control.py", "a") as f:
        f.write(LAW)
    laws = pkg / "core" / "laws.py"
    entry = '    "proportional": "control:ProportionalLaw",\n'
    laws.write_text(laws.read_text().replace("LAWS = {\n", "LAWS = {\n" + entry))
    changed = _changed(ROOT / "tether_capture", pkg)
    assert changed == ["core/control.py", "core/laws.py"]      # the extending row: at most 3 files

    kp = 5.0
    values = yaml.safe_load((ROOT / "config" / "scenarios" / "table4_case1.yaml").read_text())
    params = values["/**"]["ros__parameters"]
    params.update(step_s=120.0, length_profile=[1.0, 1.001, 1.002, 1.0], controller_law="proportional", k1=kp,
                  tension_min_n=T_MIN, tension_max_n=T_MAX)
    path = tmp_path / "proportional.yaml"
    path.write_text(yaml.safe_dump(values))
    params.update(controller_law="eq43")
    eq43_path = tmp_path / "eq43.yaml"
    eq43_path.write_text(yaml.safe_dump(values))

    out = run_copied(root, ["-c", CHILD, str(path), str(eq43_path), str(kp)], timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert Path(r["package"]).resolve().is_relative_to(root.resolve())

    # the node suite and the in-core runner held the law's tension (clamped), step for step
    assert r["suite_steps"] == r["core_steps"]
    assert sum(T_MIN < law < T_MAX for _, law in r["core"]) > 20
    for held, law in r["suite"] + r["core"]:
        assert held == pytest.approx(min(max(law, T_MIN), T_MAX), rel=1e-12, abs=1e-9)
    assert [h for h, _ in r["suite"]] == pytest.approx([h for h, _ in r["core"]], rel=1e-12, abs=1e-9)
    # ... which is not eq (43)'s: its k2 lambda' term is absent
    diffs = [abs(a[0] - b[0]) / abs(b[0]) for a, b in zip(r["core"][1:], r["eq43"][1:])]
    assert max(diffs) > 1e-5
    # the Monte Carlo without dispersions flew it too: the in-core run's e2 and eq-29 tension
    for row in r["rows"]:
        assert row["e2_min"] == pytest.approx(r["core_e2_min"], rel=1e-12)
        assert row["tension_max_n"] == pytest.approx(r["core_tcm_max"], rel=1e-12)
    assert not math.isclose(r["core_e2_min"], r["eq43_e2_min"], rel_tol=1e-9)
