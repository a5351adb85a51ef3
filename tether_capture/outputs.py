"""Writing results so that nothing is lost: atomic files, CSV/NPZ/JSON/PNG."""
from __future__ import annotations

import csv
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from .core import InputError


def ensure_writable_dir(path: Path, what: str = "output") -> Path:
    """Create ``path`` and check a file can be written there, before any work starts."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(what, str(path), f"a writable directory ({exc.strerror})") from None
    return path


def _atomic(path: Path, write):
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_json(path, obj):
    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(obj, fh, indent=2, allow_nan=False)
            fh.write("\n")
    return _atomic(path, w)


def write_table(path, columns: dict):
    """Columns of equal length to CSV (by suffix .csv) or NPZ (.npz)."""
    path = Path(path)
    names = list(columns)
    if path.suffix == ".npz":
        def w(tmp):
            with open(tmp, "wb") as fh:
                np.savez(fh, **{k: np.asarray(v) for k, v in columns.items()})
    else:
        def w(tmp):
            arr = np.column_stack([np.asarray(columns[k], float) for k in names])
            with open(tmp, "w", newline="", encoding="utf-8") as fh:
                writer = csv.writer(fh)
                writer.writerow(names)
                for row in arr:
                    writer.writerow([repr(float(v)) for v in row])
    return _atomic(path, w)


def save_figure(fig, path):
    def w(tmp):
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    return _atomic(path, w)
