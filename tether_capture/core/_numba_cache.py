"""Where numba keeps the compiled core: a directory keyed by the core's source.

numba's own cache invalidates a function when ITS file changes, not when a
function it calls (in another file) changes, so a cached integrator could keep
an old right-hand side. Keying the cache directory by a hash of every core
source file makes any edit start from a clean cache; otherwise the compile is
paid once per machine. A NUMBA_CACHE_DIR set by the user wins.

Each version leaves a directory (tens of MB), so a version seen for the first time
removes the others that no process has used for KEEP_UNUSED_S, beyond the KEEP
most recently used ones (a use touches its directory; a checkout running beside
this one keeps its own).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import sys
import time
from pathlib import Path

KEEP = 4                     # versions kept whatever their age
KEEP_UNUSED_S = 3600.0       # older unused versions than this go (beyond KEEP)


def prune(root: Path, current: Path, now: float | None = None) -> list:
    """Remove root's numba-* directories other than ``current`` beyond the KEEP most recently
    used that nobody used for KEEP_UNUSED_S; returns what was removed."""
    now = time.time() if now is None else now
    try:
        others = sorted((d for d in root.glob("numba-*") if d.is_dir() and d != current),
                        key=lambda d: d.stat().st_mtime, reverse=True)
    except OSError:
        return []
    removed = []
    for d in others[KEEP:]:
        try:
            if now - d.stat().st_mtime > KEEP_UNUSED_S:
                shutil.rmtree(d, ignore_errors=True)
                removed.append(d)
        except OSError:
            pass
    return removed


def configure() -> str | None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    from importlib.util import find_spec   # not `import numba` (nor importlib.metadata): a light command starts fast

    here = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for src in sorted(here.glob("*.py")):
        digest.update(src.name.encode())
        digest.update(src.read_bytes())
    spec = find_spec("numba")   # the installed numba: its place and its files' dates and sizes stand for its version
    if spec is not None and spec.origin:
        numba_dir = Path(spec.origin).parent
        for name in ("__init__.py", "_version.py"):
            f = numba_dir / name
            if f.is_file():
                st = f.stat()
                digest.update(f"{f}:{st.st_size}:{st.st_mtime_ns}".encode())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    target = base / "tether_capture" / f"numba-{digest.hexdigest()[:16]}"
    fresh = not target.is_dir() or not any(target.iterdir())
    try:
        target.mkdir(parents=True, exist_ok=True)
        os.utime(target)     # used now (what prune() goes by)
    except OSError:
        return None   # numba falls back to its default locations
    if fresh:
        prune(target.parent, target)
    numba = sys.modules.get("numba")
    if numba is not None:   # imported before the core: numba has read its configuration already
        numba.config.CACHE_DIR = str(target)
    else:   # numba reads it when first imported (child processes inherit the same directory)
        os.environ["NUMBA_CACHE_DIR"] = str(target)
    if fresh:
        # nothing compiled for these sources yet: the first calls compile (tens of seconds)
        print("tether_capture: compiling the numba core on first use (once per machine and "
              "version; `make setup` does it ahead)...", file=sys.stderr)
    return str(target)


CACHE_DIR = configure()
