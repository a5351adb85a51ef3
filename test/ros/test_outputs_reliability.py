"""Outputs under stress: dangling links, a path taken by another recording, a full disk."""
import errno
import json
import os

import pytest

from suite_helpers import SCENARIOS, scenario
from tether_capture import bag as bagmod
from tether_capture import cli
from tether_capture.core import InputError

VENUS = str(SCENARIOS / "table3_venus.yaml")


def _one_failure(capsys, argv, expect=2):
    code = cli.main(argv + ["--json"])
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert code == expect, cap.err[-400:]
    assert len(lines) == 1 and len(lines[0]) < 300, cap.err[-400:]
    objs = cap.out.strip().splitlines()
    assert len(objs) == 1, cap.out
    obj = json.loads(objs[0])
    assert obj["exit_status"] == expect
    return lines[0]


def test_a_dangling_symlink_is_refused_as_a_bag_location(tmp_path, capsys):
    link = tmp_path / "link"
    os.symlink(tmp_path / "nowhere" / "bag", link)
    line = _one_failure(capsys, ["run", VENUS, "--step-s", "200", "--record", str(link), "--no-progress"])
    assert "record" in line


def test_a_path_taken_by_another_recording_in_between(tmp_path):
    """Two recordings to one new path: the check passes for both, the second one to open loses
    with an InputError (one line at the command line), never a traceback."""
    path = tmp_path / "bag"
    scen_yaml = bagmod.scenario_yaml_text(scenario("table3_venus"))
    first = bagmod.BagWriter(path, scenario_yaml=scen_yaml)
    try:
        with pytest.raises(InputError) as info:
            bagmod.BagWriter(path, scenario_yaml=scen_yaml)
        assert info.value.parameter == "record"
    finally:
        first.close()
    assert bagmod.read_bag(path).scenario_yaml == scen_yaml   # the first recording is intact


def _enospc(*_a, **_k):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_while_simulating_is_one_line_and_json(tmp_path, capsys, monkeypatch):
    from tether_capture import outputs
    monkeypatch.setattr(outputs, "write_table", _enospc)
    line = _one_failure(capsys, ["simulate", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16",
                                 "--out", str(tmp_path / "s"), "--no-plot"])
    assert "No space left" in line


def test_a_full_disk_while_recording_is_one_line_and_json(tmp_path, capsys, monkeypatch):
    path = tmp_path / "bag"
    calls = {"n": 0}
    real = bagmod.BagWriter._write_many

    def fill_up(self, records):
        calls["n"] += 1
        if calls["n"] > 3:
            _enospc()
        return real(self, records)
    monkeypatch.setattr(bagmod.BagWriter, "_write_many", fill_up)
    line = _one_failure(capsys, ["run", VENUS, "--step-s", "50", "--record", str(path), "--no-progress"])
    assert "record" in line and "No space left" in line


def test_report_stops_on_ctrl_c_and_leaves_no_temporary_files(tmp_path):
    import signal
    import subprocess
    import sys
    from pathlib import Path
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    exe = Path(sys.executable).with_name("tether-capture")
    proc = subprocess.Popen([str(exe), "report", str(tmp_path / "rep"), "--quick"], stderr=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True,
                            env=dict(os.environ, AMENT_PREFIX_PATH=sys.prefix, TMPDIR=str(scratch)))
    first = proc.stderr.readline()
    assert first.startswith("report:"), first
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-300:]
    assert "interrupted" in err.strip().splitlines()[-1]
    assert not list(scratch.iterdir())          # nothing left behind in the temporary directory
