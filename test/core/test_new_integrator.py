"""A new integrator is a class behind the solver seam and its name: docs/extending.md's row, made.

On a copy of the package, scipy's RK45 is added as docs/extending.md says (a class in core/ode.py,
its line in integrators.py: two files), and every command that integrates runs with
``--integrator rk45``. Each must say it ran with it (its JSON, or the search's manifest) and agree
with the compiled DOP853 on the same input to the tolerance both were asked for: an independent
method of another order reaching the same numbers is the check that the name reached the solver
and that the solver's interpolant (re-expressed in the DOP853 layout the searches read) is right.
"""
import json

import numpy as np
import pytest

from suite_helpers import copied_package, run_copied


RK45_CLASS = '''

class ScipyRK45(ScipySolver):
    """scipy.integrate.RK45 behind the seam (Dormand-Prince 5(4), quartic interpolant)."""

    METHOD = "RK45"
'''

FLYBY = ["--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16"]
LOOSE = ["--rtol", "1e-7", "--atol", "1e-7"]   # RK45 is fifth order: a looser tolerance keeps it cheap
GRID = ["--planet", "venus", "--theta-step-deg", "180", "--rate-step-deg-s", "0.16", "--rate-max-deg-s", "0.16",
        "--workers", "1", "--no-progress"]   # four sizings

# Every command that integrates, with small inputs: (name, arguments, output directory option)
COMMANDS = {
    "simulate": ["simulate", *FLYBY, *LOOSE],
    "size": ["size", *FLYBY, *LOOSE],
    "elastic": ["elastic", *FLYBY, *LOOSE, "--tether-mass-kg", "40"],
    "threebody": ["threebody", *FLYBY, "--orbits", "0.05", "--orientations", "1"],
    "search": ["search", *GRID],
    "sweep-length": ["sweep-length", *GRID, "--lengths-km", "100"],
}
WRITES = {"threebody", "search", "sweep-length"}

DRIVER = """
import contextlib, io, json, sys, time
from tether_capture.cli import main
out = {}
for name, argv in json.loads(sys.argv[1]).items():
    buf = io.StringIO()
    cpu = time.process_time()
    with contextlib.redirect_stdout(buf):
        status = main(argv)
    print(f"{name}: {time.process_time() - cpu:.1f} s CPU", file=sys.stderr)
    out[name] = {"status": status, "json": json.loads(buf.getvalue())}
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The commands on a copy of the package with RK45 added, with rk45 and with compiled."""
    tmp = tmp_path_factory.mktemp("rk45")
    root = copied_package(tmp)
    ode = root / "tether_capture" / "core" / "ode.py"
    ode.write_text(ode.read_text() + RK45_CLASS)
    names = root / "tether_capture" / "integrators.py"
    text = names.read_text()
    assert '    "scipy": ' in text
    names.write_text(text.replace('    "scipy": ', '    "rk45": "ScipyRK45",\n    "scipy": ', 1))
    argvs = {}
    for integrator in ("rk45", "compiled"):
        for name, argv in COMMANDS.items():
            extra = ["--out", str(tmp / integrator / name)] if name in WRITES else []
            argvs[f"{name}/{integrator}"] = [*argv, *extra, "--integrator", integrator, "--json"]
    done = run_copied(root, ["-c", DRIVER, json.dumps(argvs)], timeout=1800, env={"MPLBACKEND": "Agg"})
    assert done.returncode == 0, done.stderr[-3000:]
    (tmp / "cpu.txt").write_text(done.stderr)
    return tmp, json.loads(done.stdout.splitlines()[-1])


@pytest.mark.parametrize("name", ["simulate", "size", "elastic", "threebody"])
def test_the_flyby_commands_run_with_the_new_integrator(runs, name):
    _, out = runs
    new, ref = out[f"{name}/rk45"]["json"], out[f"{name}/compiled"]["json"]
    assert new["integrator"] == "rk45" and ref["integrator"] == "compiled"
    assert out[f"{name}/rk45"]["status"] == out[f"{name}/compiled"]["status"]
    assert new["e2_min"] == pytest.approx(ref["e2_min"], abs=1e-6)
    if "rhs_evaluations" in new:   # another method: another count of right-hand-side evaluations
        assert new["rhs_evaluations"] != ref["rhs_evaluations"]
    for key in ("tension_max_n", "tension_cm_max_n", "tether_mass_kg"):
        if key in new:
            assert new[key] == pytest.approx(ref[key], rel=1e-4), key


def test_the_three_body_propagation_runs_with_the_new_integrator(runs):
    _, out = runs
    new, ref = out["threebody/rk45"]["json"], out["threebody/compiled"]["json"]
    assert [r["outcome"] for r in new["runs"]] == [r["outcome"] for r in ref["runs"]]
    assert new["max_distance_hill"] == pytest.approx(ref["max_distance_hill"], rel=1e-6)
    assert new["jacobi_drift_max"] < 1e-8   # the Jacobi constant held by the new solver as well


@pytest.mark.parametrize("name", ["search", "sweep-length"])
def test_the_searches_run_with_the_new_integrator(runs, name):
    """Each grid point's sizing (the search's chunk files) with RK45 is the compiled DOP853's."""
    tmp, out = runs
    assert out[f"{name}/rk45"]["status"] == 0
    manifests = sorted((tmp / "rk45" / name).rglob("manifest.json"))
    assert manifests and all(json.loads(m.read_text())["integrator"] == "rk45" for m in manifests)
    chunks = [p for p in (tmp / "rk45" / name).rglob("*.npz") if not p.name.startswith(".") and p.name != "grid.npz"]
    assert chunks
    for path in chunks:
        new, ref = np.load(path), np.load(tmp / "compiled" / name / path.relative_to(tmp / "rk45" / name))
        assert np.all(np.isfinite(new["tether_mass_kg"]))
        np.testing.assert_allclose(new["tether_mass_kg"], ref["tether_mass_kg"], rtol=1e-5)
        np.testing.assert_allclose(new["e2_min"], ref["e2_min"], rtol=0, atol=1e-6)
