"""How long each long command takes to stop after SIGTERM (the issue asks for < 2 s).

Speed is measured here, never asserted in a test: run it on the machine you care about.

    .venv/bin/python benchmarks/signal_latency.py
"""
import signal
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "test"))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "test" / "ros"))   # test_interrupts moved there
from test_interrupts import EXE, long_commands  # noqa: E402

import os  # noqa: E402
import subprocess  # noqa: E402


def main():
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'command':18s} {'signal -> exit (s)':>18s} {'status':>7s}")
        for name, argv in long_commands(Path(tmp)).items():
            proc = subprocess.Popen([str(EXE), *argv, "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    env=dict(os.environ, AMENT_PREFIX_PATH=sys.prefix))
            proc.stderr.read(1)
            time.sleep(1.0)          # well into the work
            t0 = time.monotonic()
            proc.send_signal(signal.SIGTERM)
            proc.communicate(timeout=300)
            print(f"{name:18s} {time.monotonic() - t0:18.2f} {proc.returncode:7d}")


if __name__ == "__main__":
    main()
