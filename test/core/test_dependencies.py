"""package.xml and setup.py declare what the code imports (so that rosdep, colcon and pip agree)."""
import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# import name -> (package.xml key, pip distribution or None for a ROS package)
KEYS = {
    "rclpy": ("rclpy", None), "rcl_interfaces": ("rcl_interfaces", None),
    "builtin_interfaces": ("builtin_interfaces", None), "rosgraph_msgs": ("rosgraph_msgs", None),
    "diagnostic_msgs": ("diagnostic_msgs", None),
    "ament_index_python": ("ament_index_python", None), "tether_capture_msgs": ("tether_capture_msgs", None),
    "numpy": ("python3-numpy", "numpy"), "scipy": ("python3-scipy", "scipy"), "numba": ("python3-numba", "numba"),
    "llvmlite": ("python3-llvmlite", "llvmlite"),
    "yaml": ("python3-yaml", "pyyaml"), "matplotlib": ("python3-matplotlib", "matplotlib"),
    "tqdm": ("python3-tqdm", "tqdm"), "rosbags": ("python3-rosbags", "rosbags"), "mcap": ("python3-mcap", "mcap"),
    "distributed": ("python3-distributed", "dask[distributed]"),
    "pytest": ("python3-pytest", "pytest"), "hypothesis": ("python3-hypothesis", "hypothesis"),
    "mcap_ros2": ("python3-mcap-ros2-support", "mcap-ros2-support"),
    "std_msgs": ("std_msgs", None), "geometry_msgs": ("geometry_msgs", None),
    "visualization_msgs": ("visualization_msgs", None),
    "foxglove": ("python3-foxglove-sdk", "foxglove-sdk"), "websockets": ("python3-websockets", "websockets"),
}
# imported only where asked for (search --scheduler, run --foxglove), with a clear error when missing
OPTIONAL = {"distributed", "foxglove"}


def imported_modules(paths) -> set:
    """Top-level names of every import in ``paths`` (in functions too), not the stdlib, not our own."""
    names = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != "tether_capture"}


def package_xml(tag) -> set:
    root = ET.parse(ROOT / "package.xml").getroot()
    return {e.text.strip() for e in root.iter(tag)}


def test_package_xml_lists_exactly_what_the_package_imports():
    used = imported_modules((ROOT / "tether_capture").rglob("*.py"))
    unknown = used - set(KEYS)
    assert not unknown, f"add these imports to KEYS and package.xml: {sorted(unknown)}"
    assert {KEYS[m][0] for m in used} == package_xml("exec_depend")


def test_package_xml_lists_what_the_tests_import():
    used = imported_modules((ROOT / "test").rglob("*.py")) - {"conftest", "suite_helpers"}
    runtime = {KEYS[m][0] for m in imported_modules((ROOT / "tether_capture").rglob("*.py"))}
    assert {KEYS[m][0] for m in used} - runtime <= package_xml("test_depend")


def test_setup_py_requires_the_runtime_python_packages():
    text = (ROOT / "setup.py").read_text()
    block = re.search(r"install_requires=\[(.*?)\]", text, re.S).group(1)
    required = {re.split(r"[<>=\[]", r)[0] for r in re.findall(r'"([^"]+)"', block)}
    used = imported_modules((ROOT / "tether_capture").rglob("*.py")) - OPTIONAL
    pip_names = {KEYS[m][1].split("[")[0] for m in used if KEYS[m][1]}
    assert pip_names == required
    for name in OPTIONAL:
        assert KEYS[name][1] in text          # in extras_require


def test_the_integrator_has_scipys_tableau_without_importing_scipy_integrate():
    """core/dop853.py reads scipy's DOP853 coefficients from their file: the very numbers of the
    module scipy itself imports, and a process that integrates does not load all of scipy.integrate
    (1.2 s of every node's start when it did)."""
    import subprocess

    import numpy as np

    code = "import sys, tether_capture.core.dop853, tether_capture.core.stepper; print('scipy.integrate' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "False"
    from scipy.integrate._ivp import dop853_coefficients as scipy_tableau
    from tether_capture.core import dop853

    for name in ("A", "B", "C", "E3", "E5", "D"):
        assert np.array_equal(getattr(dop853, name), getattr(scipy_tableau, name)), name
    assert ((dop853.N_STAGES, dop853.N_STAGES_EXTENDED, dop853.INTERPOLATOR_POWER)
            == (scipy_tableau.N_STAGES, scipy_tableau.N_STAGES_EXTENDED, scipy_tableau.INTERPOLATOR_POWER))
