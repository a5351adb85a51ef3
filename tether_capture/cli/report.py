"""``tether-capture report``: the paper reproduction report (Markdown + HTML + PNG)."""
from __future__ import annotations

import sys
from pathlib import Path

from ._common import EXIT_OK, emit, set_domain_id

NAME = "report"
HELP = "the paper reproduction report (Markdown + HTML + PNG)"


def add_arguments(rr):
    rr.add_argument("outdir")
    rr.add_argument("--quick", action="store_true", help="reduced resolution, about a minute")
    rr.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID for the report's suite runs")
    rr.add_argument("--json", action="store_true")


def main(args):
    from ..analysis.report import write_report
    from ..outputs import ensure_writable_dir

    import shutil
    import tempfile

    ensure_writable_dir(Path(args.outdir), "outdir")
    if args.domain_id is not None:
        set_domain_id(args.domain_id)
    say = (lambda m: print(f"report: {m}", file=sys.stderr)) if not args.json else (lambda m: None)
    # every temporary file of the report lives under one directory that goes whatever ends the
    # command (a signal, an error): nothing is left in /tmp
    saved, scratch = tempfile.tempdir, tempfile.mkdtemp(prefix="tether_capture_report_run_")
    tempfile.tempdir = scratch
    try:
        res = write_report(args.outdir, quick=args.quick, progress=say)
    finally:
        tempfile.tempdir = saved
        shutil.rmtree(scratch, ignore_errors=True)
    emit(args, res, f"wrote {res['report_md']}, {res['report_html']} ({len(res['figures'])} figures) "
                     f"in {res['wall_s']:.0f} s")
    return EXIT_OK
