"""docs/extending.md's common changes, each made on a copy of the package and run: the files its
row names are the only ones edited."""
import json
import re
from pathlib import Path

from suite_helpers import ROOT, copied_package, run_copied

EXTENDING = ROOT / "docs" / "extending.md"


def row_files(change: str) -> list:
    """The files the row ``change`` of the table names (its second column)."""
    for line in EXTENDING.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 3 and cells[0] == change:
            return re.findall(r"`([^`]+)`", cells[1])
    raise AssertionError(f"no row {change!r} in docs/extending.md")


def test_every_row_names_at_most_three_files():
    rows = [line for line in EXTENDING.read_text().splitlines() if line.startswith("| ") and "---" not in line]
    changes = [c.strip("| ").split(" |")[0] for c in rows[1:]]
    assert changes, "the table of common changes is empty"
    for change in changes:
        assert 1 <= len(row_files(change)) <= 3, change


def test_a_command_in_its_two_files(tmp_path):
    """A command module and its entry in COMMAND_MODULES: --help lists it, it parses its flag with
    the strict parser and prints one JSON object."""
    assert row_files("a command") == ["cli/<command>.py", "cli/__init__.py"]
    probe = '''"""A probe command."""
NAME = "probe-speed"
HELP = "print a speed given in m/s"


def add_arguments(parser):
    parser.add_argument("--speed-m-s", type=float, required=True, help="a speed (m/s)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")


def main(args):
    from ._common import emit
    emit(args, {"speed_m_s": args.speed_m_s}, f"{args.speed_m_s} m/s")
    return 0
'''

    def register(text):
        text, n = re.subn(r"^(COMMAND_MODULES = \()", r"\1probe_speed, ", text, flags=re.M)
        assert n == 1
        return text.replace("from . import (", "from . import (probe_speed, ", 1)

    root = copied_package(tmp_path, {"tether_capture/cli/probe_speed.py": probe,
                                     "tether_capture/cli/__init__.py": register})
    listed = run_copied(root, ["-m", "tether_capture.cli", "--help"])
    assert listed.returncode == 0 and "probe-speed" in listed.stdout, listed.stderr
    ran = run_copied(root, ["-m", "tether_capture.cli", "probe-speed", "--speed-m-s", "3.5", "--json"])
    assert ran.returncode == 0, ran.stderr
    assert json.loads(ran.stdout)["speed_m_s"] == 3.5
    bad = run_copied(root, ["-m", "tether_capture.cli", "probe-speed", "--speed-m-s", "fast"])
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
