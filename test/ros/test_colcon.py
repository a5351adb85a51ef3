"""A colcon workspace: both packages build with the README's command, the installed CLI and
every node run without --symlink-install (config from the share directory), and `colcon test`
runs this suite and fails when a test fails."""
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = ["colcon", "build", "--paths", "src/tether_capture", "src/tether_capture/msg_defs/tether_capture_msgs"]
TEST = ["colcon", "test", "--paths", "src/tether_capture", "--return-code-on-test-failure"]
EXECUTABLES = ("tether-capture", "tether_dynamics", "tether_controller", "length_profile", "release_monitor",
               "bag_recorder")
SKIP = {".venv", ".git", "out", "build", "install", "log", ".pytest_cache", "__pycache__"}


def _in_workspace(ws, command, timeout=900, cwd=None):
    """``command`` (a shell line) with the workspace's install/setup.bash sourced."""
    env = dict(os.environ, PATH=str(Path(sys.executable).parent) + os.pathsep + os.environ["PATH"])
    env.pop("AMENT_PREFIX_PATH", None)
    env.pop("PYTHONPATH", None)
    return subprocess.run(["bash", "-c", f". {ws}/install/setup.bash && {command}"], cwd=cwd or ws, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp("colcon_ws")
    shutil.copytree(ROOT, ws / "src" / "tether_capture",
                    ignore=lambda d, names: [n for n in names if n in SKIP or n.endswith(".egg-info")])
    env = dict(os.environ, PATH=str(Path(sys.executable).parent) + os.pathsep + os.environ["PATH"])
    proc = subprocess.run(BUILD, cwd=ws, env=env, capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "2 packages finished" in proc.stdout
    return ws


@pytest.mark.slow
def test_installed_executables_and_config(workspace):
    lib = workspace / "install" / "tether_capture" / "lib" / "tether_capture"
    for exe in EXECUTABLES:        # where `ros2 run tether_capture <exe>` looks
        assert os.access(lib / exe, os.X_OK), exe
    share = workspace / "install" / "tether_capture" / "share" / "tether_capture"
    for sub in ("", "scenarios", "control"):
        src = sorted(p.name for p in (ROOT / "config" / sub).glob("*.yaml"))
        assert src and sorted(p.name for p in (share / "config" / sub).glob("*.yaml")) == src
    # the installed copy is what runs, and it finds its config through ament_index
    proc = _in_workspace(workspace, f"cd / && {sys.executable} -c 'import tether_capture, tether_capture_msgs; "
                                    "from tether_capture import data; print(tether_capture.__file__); "
                                    "print(tether_capture_msgs.__file__); print(data.config_dir())'")
    assert proc.returncode == 0, proc.stderr
    pkg, msgs, config = proc.stdout.split()
    assert pkg.startswith(str(workspace / "install" / "tether_capture"))
    assert msgs.startswith(str(workspace / "install" / "tether_capture_msgs"))
    assert config == str(share / "config")


@pytest.mark.slow
def test_installed_cli_runs_a_scenario(workspace):
    lib = workspace / "install" / "tether_capture" / "lib" / "tether_capture"
    share = workspace / "install" / "tether_capture" / "share" / "tether_capture"
    proc = _in_workspace(workspace, f"{lib}/tether-capture run {share}/config/scenarios/table3_venus.yaml "
                                    "--step-s 100 --json --no-progress", cwd="/")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout)
    assert out["captured"] and out["release"]["payload"]["e"] < 0.995


@pytest.mark.slow
def test_installed_nodes_run_as_processes(workspace, tmp_path):
    lib = workspace / "install" / "tether_capture" / "lib" / "tether_capture"
    scen = workspace / "install" / "tether_capture" / "share" / "tether_capture" / "config" / "scenarios"
    args = f"--ros-args --params-file {scen}/table4_case1.yaml -p step_s:=100.0"
    env = dict(os.environ, PATH=str(Path(sys.executable).parent) + os.pathsep + os.environ["PATH"])
    env.pop("AMENT_PREFIX_PATH", None)
    others = [subprocess.Popen(["bash", "-c", f". {workspace}/install/setup.bash && exec {lib}/{exe} {args}"],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
              for exe in ("release_monitor", "tether_controller", "length_profile")]
    bag = tmp_path / "bag"
    others.append(subprocess.Popen(["bash", "-c", f". {workspace}/install/setup.bash && exec {lib}/bag_recorder "
                                   f"--ros-args -p bag_path:={bag} -p scenario_file:={scen}/table4_case1.yaml"],
                                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
    try:
        # three tether_state readers before step 0: the controller, the release monitor, the recorder
        dyn = _in_workspace(workspace, f"{lib}/tether_dynamics {args} -p min_state_subscribers:=3", cwd="/")
        assert dyn.returncode == 0, dyn.stderr[-2000:]
    finally:
        for p in others:
            p.send_signal(signal.SIGINT)
        codes = [p.wait(timeout=60) for p in others]
    assert codes == [0, 0, 0, 0], [p.stderr.read()[-1000:] for p in others]
    from tether_capture import bag as bagmod
    info = bagmod.read_bag(bag)
    assert info.counts["/tether_state"] == 114            # 0..113: every state, the final one included
    assert info.counts["/tension_command"] >= 100         # its reader may join a few commands late
    # and a bad parameter is one line and exit 2 for every installed node
    for exe in ("tether_dynamics", "tether_controller", "length_profile", "release_monitor"):
        proc = _in_workspace(workspace, f"{lib}/{exe} {args} -p step_s:=-5.0 -p k1:=-1.0 -p capture_eccentricity:=7.0")
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, (exe, proc.stderr)


@pytest.mark.slow
def test_colcon_test_runs_the_suite_and_fails_on_a_failing_test(workspace):
    proc = _in_workspace(workspace, " ".join(TEST + ["--pytest-args", "test/core/test_dependencies.py",
                                                     "test/ros/test_scenarios.py"]))
    assert proc.returncode == 0, proc.stdout[-3000:]
    result = _in_workspace(workspace, "colcon test-result --all")
    assert "0 errors, 0 failures" in result.stdout and " 0 tests" not in result.stdout, result.stdout
    failing = workspace / "src" / "tether_capture" / "test" / "test_zz_failing.py"
    failing.write_text("def test_fails():\n    assert 1 + 1 == 3\n")
    try:
        proc = _in_workspace(workspace, " ".join(TEST + ["--pytest-args", "test/core/test_dependencies.py",
                                                         str(failing)]))
        assert proc.returncode != 0
        result = _in_workspace(workspace, "colcon test-result --all")
        assert "1 failure" in result.stdout, result.stdout
    finally:
        failing.unlink()
