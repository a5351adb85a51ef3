"""The numba cache directory per core version: old unused versions are removed, recent ones kept."""
import os
import subprocess
import sys
import time
from pathlib import Path


def test_a_new_core_version_prunes_old_unused_cache_versions(tmp_path):
    root = tmp_path / "tether_capture"
    now = time.time()
    ages = {f"numba-{i:016x}": age for i, age in enumerate([10.0, 20.0, 30.0, 40.0, 2 * 3600.0, 3 * 86400.0, 50.0])}
    for name, age in ages.items():
        d = root / name
        d.mkdir(parents=True)
        (d / "f.nbi").write_bytes(b"x")
        os.utime(d, (now - age, now - age))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", "from tether_capture.core import _numba_cache as c; print(c.CACHE_DIR)"],
                         env=env, capture_output=True, text=True, check=True)
    current = Path(out.stdout.strip())
    assert current.parent == root and current.is_dir() and "compiling" in out.stderr
    left = {d.name for d in root.iterdir()} - {current.name}
    # the 4 most recently used stay, and so does one used within the hour; the 2-h and 3-day ones go
    assert left == {n for n, age in ages.items() if age < 3600.0}
