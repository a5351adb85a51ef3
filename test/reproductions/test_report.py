"""The paper reproduction report (quick version): tables with the paper's columns, computed marks."""
from pathlib import Path

import pytest

from tether_capture.analysis.report import NO, OK, write_report


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return write_report(out, quick=True, progress=lambda m: None), out


@pytest.mark.slow      # the longest default test (about 70 s idle): the suite kept under CI's 10 minutes
def test_quick_report_tables_and_marks(quick_report):
    res, out = quick_report
    md = Path(res["report_md"]).read_text()
    for column in ("e paper", "e ours", "Δv km/s paper", "m_prop kg paper", "θ0 paper", "θ0 ours", "d mm paper",
                   "mt kg paper", "mt ours", "saving % paper", "J paper m/s", "J ours m/s"):
        assert column in md
    # the marks are the verdicts, computed
    assert res["verdicts"]["table2"] and res["verdicts"]["table3"]
    assert res["verdicts"]["table4_case1"]
    summary = md.split("## Summary")[1]
    for item, good in res["verdicts"].items():
        assert f"| {item} | {OK if good else NO} |" in summary
    assert Path(res["report_html"]).read_text().count("<img") == len(res["figures"]) >= 15
    for f in res["figures"]:
        assert Path(f).read_bytes()[:4] == b"\x89PNG"
    assert "Readings of the paper" in md and "Run time" in md
