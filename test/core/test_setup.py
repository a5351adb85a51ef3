"""The set-up's install order: the message package builds beside the rest of the install, so what
it needs must be installed before it starts (the Makefile's recipe, read through `make -n`)."""
import re
import shlex
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MSGS = ROOT / "msg_defs" / "tether_capture_msgs"


def _install_steps(tmp_path):
    """The pip installs of the stamp's recipe for a venv that does not exist yet, in order: each
    as the list of what it names, with ``"msgs"`` for the message package's own build."""
    out = subprocess.run(["make", "-n", f"VENV={tmp_path / 'venv'}", f"{tmp_path / 'venv'}/.installed"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout
    steps = []
    for cmd in re.split(r"&&|;|&(?!&)|\n", out.replace("\\\n", " ")):
        words = shlex.split(cmd)
        if "pip" not in words or "install" not in words:
            continue
        named = [w for w in words[words.index("install") + 1:] if not w.startswith("-")]
        steps.append(["msgs"] if any(w.endswith("msg_defs/tether_capture_msgs") for w in named) else named)
    return steps


def _names(requirements):
    return {re.split(r"[\[<>=~! ]", r, maxsplit=1)[0].lower().replace("_", "-") for r in requirements}


def test_what_the_message_build_needs_is_installed_before_it_starts(tmp_path):
    steps = _install_steps(tmp_path)
    at = steps.index(["msgs"])
    before = set().union(*(_names(s) for s in steps[:at]))
    # its package.xml's build dependencies, as the ros-jazzy wheels that carry them
    xml = ET.parse(MSGS / "package.xml").getroot()
    ros = {e.text.strip() for tag in ("buildtool_depend", "depend", "build_depend") for e in xml.iter(tag)}
    # the ROS packages its CMakeLists.txt requires (the interpreter aside; rclcpp is only looked for)
    cmake = set(re.findall(r"find_package\((\w+) REQUIRED", (MSGS / "CMakeLists.txt").read_text())) - {"Python3"}
    wanted = {"ros-jazzy-" + n.replace("_", "-") for n in ros | cmake}
    # its build backend and the generators' own needs (numpy: the Python bindings' C code)
    wanted |= {"scikit-build-core", "cmake", "catkin-pkg", "numpy"}
    assert wanted <= before, f"installed only after the message build starts: {sorted(wanted - before)}"
    # and the rest of requirements.txt, the package itself, come after it starts (beside it)
    assert any("requirements.txt" in s for s in steps[at + 1:]) and ["."] in steps[at + 1:]
