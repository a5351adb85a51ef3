"""The numba cache, one directory per module and version: old unused versions are removed,
recent ones kept; a comment compiles nothing; a change compiles again what depends on it."""
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import tether_capture
from tether_capture.core import _numba_cache

PACKAGE = Path(tether_capture.__file__).resolve().parent


def _env(xdg):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES")}
    env["XDG_CACHE_HOME"] = str(xdg)
    return env


def test_a_new_numba_version_prunes_old_unused_cache_versions(tmp_path):
    root = tmp_path / "tether_capture"
    now = time.time()
    ages = {f"numba-{i:016x}": age for i, age in enumerate([10.0, 20.0, 30.0, 40.0, 2 * 3600.0, 3 * 86400.0, 50.0])}
    for name, age in ages.items():
        d = root / name
        d.mkdir(parents=True)
        (d / "f.nbi").write_bytes(b"x")
        os.utime(d, (now - age, now - age))
    out = subprocess.run([sys.executable, "-c", "from tether_capture.core import _numba_cache as c; print(c.CACHE_DIR)"],
                         env=_env(tmp_path), capture_output=True, text=True, check=True)
    current = Path(out.stdout.strip())
    assert current.parent == root and current.is_dir()
    left = {d.name for d in root.iterdir()} - {current.name}
    # the 4 most recently used stay, and so does one used within the hour; the 2-h and 3-day ones go
    assert left == {n for n, age in ages.items() if age < 3600.0}


def _copy_package(dest: Path) -> Path:
    shutil.copytree(PACKAGE, dest / "tether_capture", ignore=shutil.ignore_patterns("__pycache__"))
    return dest / "tether_capture"


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_a_module_key_follows_the_modules_it_imports_not_comments(tmp_path, monkeypatch):
    pkg = _copy_package(tmp_path)
    core = pkg / "core"
    monkeypatch.setattr(_numba_cache, "PACKAGE_DIR", pkg)
    monkeypatch.setattr(_numba_cache, "_ROOT", [])   # parsed every time (no keys kept on disk)

    def keys():
        monkeypatch.setattr(_numba_cache, "_PARSED", {})
        monkeypatch.setattr(_numba_cache, "_KEYS", {})
        return {f.name: _numba_cache.module_key(f) for f in core.glob("*.py")}

    before = keys()
    _edit(core / "kernels.py", "import math", "# a comment\n\n\nimport math  # and another")
    _edit(core / "kernels.py", '"""k with xs[k] <= x < xs[k+1]', '"""The index k with xs[k] <= x < xs[k+1]')
    assert keys() == before
    _edit(core / "kernels.py", "        return n - 2\n", "        return n - 3\n")
    after = keys()
    changed = {name for name in before if after[name] != before[name]}
    # kernels and what imports it, directly (dop853) or through another module (flyby via
    # dop853, extrema, ...); errors.py, hill.py and crtbp.py (the three-body equations) import
    # nothing of kernels
    assert {"kernels.py", "dop853.py", "extrema.py", "flyby.py", "conic.py"} <= changed
    assert not changed & {"errors.py", "hill.py", "crtbp.py", "jitarg.py", "msgdefs.py"}
    # a module that takes names from the core package depends on what core/__init__.py loads
    # for them, not on the core's other modules (the warm-up)
    montecarlo = pkg / "analysis" / "montecarlo" / "dispersions.py"
    before = _numba_cache.module_key(montecarlo)
    _edit(pkg / "warmup.py", "import time\n", "import time\nWARMED = True\n")
    monkeypatch.setattr(_numba_cache, "_PARSED", {})
    monkeypatch.setattr(_numba_cache, "_KEYS", {})
    assert _numba_cache.module_key(montecarlo) == before
    _edit(core / "system.py", "from . import errors\n", "from . import errors\nWARMED = True\n")
    monkeypatch.setattr(_numba_cache, "_PARSED", {})
    monkeypatch.setattr(_numba_cache, "_KEYS", {})
    assert _numba_cache.module_key(montecarlo) != before


_PROBE = textwrap.dedent("""
    import json, sys
    import numpy as np
    from tether_capture.core import dop853, kernels
    r = kernels.conic_radius(0.0, 0.5, 2.0)
    k = dop853.step_index(np.array([0.0, 1.0, 2.0, 3.0]), 5.0)
    stats = {}
    for fn in (kernels.conic_radius, dop853.step_index):
        stats[fn.__name__] = [sum(fn.stats.cache_hits.values()), sum(fn.stats.cache_misses.values())]
    print(json.dumps({"r": r, "k": int(k), "stats": stats, "file": kernels.__file__}))
""")


def test_a_comment_compiles_nothing_and_a_changed_constant_compiles_again(tmp_path):
    """Compiles two small functions of its own (in a copy of the package, with its own cache)."""
    pkg = _copy_package(tmp_path / "src")
    core = pkg / "core"
    env = _env(tmp_path / "cache")
    env["PYTHONPATH"] = str(pkg.parent)

    def probe():
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, check=True,
                             cwd=tmp_path)
        result = json.loads(out.stdout.strip().splitlines()[-1])
        assert Path(result["file"]).resolve() == (core / "kernels.py").resolve()
        return result

    first = probe()
    # the conic p / (1 + e cos f) at periapsis; the index clamped to len(xs) - 2
    assert math.isclose(first["r"], 2.0 / 1.5, rel_tol=1e-15) and first["k"] == 2
    assert all(misses > 0 and hits == 0 for hits, misses in first["stats"].values())

    # comments, blank lines and docstrings (every line below moves): nothing compiles
    _edit(core / "kernels.py", "import math", "# a comment\n\n\nimport math  # and another")
    _edit(core / "kernels.py", '"""k with xs[k] <= x < xs[k+1]', '"""The index k with xs[k] <= x < xs[k+1]')
    _edit(core / "dop853.py", "import math", "# a comment\nimport math")
    second = probe()
    assert (second["r"], second["k"]) == (first["r"], first["k"])
    assert all(hits > 0 and misses == 0 for hits, misses in second["stats"].values()), second

    # constants changed in kernels.py: its function and dop853's, which inlines interval_index,
    # compile again and give the new results
    _edit(core / "kernels.py", "return slr / (1.0 + ecc * math.cos(f))", "return slr / (2.0 + ecc * math.cos(f))")
    _edit(core / "kernels.py", "        return n - 2\n", "        return n - 3\n")
    third = probe()
    assert math.isclose(third["r"], 2.0 / 2.5, rel_tol=1e-15) and third["k"] == 1
    assert all(misses > 0 for hits, misses in third["stats"].values()), third
