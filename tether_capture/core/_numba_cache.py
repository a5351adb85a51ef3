"""Where numba keeps the compiled code of tether_capture: one directory per module and version.

numba's own cache stamps a function with its file's date and size and names it by its line,
and does not look at the files of the functions it calls (inlined or linked into it), so a
comment moves every function below it out of the cache, and an edit to kernels.py leaves a
cached integrator with the old right-hand side. Here each module of the package is keyed
instead by what it means and by what it depends on:

- a module's *text key* is a hash of its syntax tree with the docstrings taken out (no
  comments, no line numbers, no layout: ``ast.dump``);
- its *key* is a hash of the text keys of itself and of every package module it imports,
  directly or through others (``import``/``from`` statements anywhere in it, in functions
  too; a name taken from a package counts as its ``__init__``, which depends on the modules
  it names in strings, as core/__init__.py's table of lazily loaded names; this module, which
  compiles nothing, does not count);
- numba is given a locator (``ModuleLocator``, through numba's ``NUMBA_CACHE_LOCATOR_CLASSES``)
  that files a function of the package under ``<root>/<module>-<key>/``, stamped with the key
  and named without its line number.

So a comment or a docstring compiles nothing; a real change to a module compiles again the
functions of the modules that import it (directly or not) and no other. A compiled function
passed as an argument to code specialised for it (core/jitarg.py's CompiledFunction: the
searches' quantities) carries its module's key in its numba type, so that code follows the
function's module. A right-hand side (jitarg.RightHandSide) is passed as the address of its
own compiled code: the integrator does not depend on it and is compiled once for all.

The root is ``$XDG_CACHE_HOME/tether_capture/numba-<numba's install>`` (a NUMBA_CACHE_DIR set
by the user wins). Each module version leaves a directory (up to a few MB), so a version seen
for the first time removes that module's others that no process has used for KEEP_UNUSED_S,
beyond the KEEP most recently used ones (a use touches its directory; two checkouts with the
same sources share their directories).

This module imports no numba, nor anything a light command would not load (it starts fast):
numba reads the locator's name when it is first imported.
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

PACKAGE = "tether_capture"
KEY_RULES = 2                # the version of the rules below, in the keys kept on disk
PACKAGE_DIR = Path(__file__).resolve().parent.parent
LOCATOR = f"{__name__}.ModuleLocator"
NUMBA_LOCATORS = "UserProvidedCacheLocator,InTreeCacheLocator,UserWideCacheLocator,IPythonCacheLocator,ZipCacheLocator"


def prune(root: Path, current: Path, now: float | None = None, pattern: str = "numba-*") -> list:
    """Remove root's ``pattern`` directories other than ``current`` beyond the KEEP most
    recently used that nobody used for KEEP_UNUSED_S; returns what was removed."""
    now = time.time() if now is None else now
    try:
        others = sorted((d for d in root.glob(pattern) if d.is_dir() and d != current),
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


# --- the keys: a module's syntax tree and its imports within the package ----------------------
def _module_name(path: Path) -> str | None:
    """``tether_capture.core.kernels`` for .../tether_capture/core/kernels.py (a package's
    ``__init__.py``: the package); None outside the package."""
    try:
        rel = path.resolve().relative_to(PACKAGE_DIR)
    except ValueError:
        return None
    parts = [PACKAGE, *rel.with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _module_file(name: str) -> Path | None:
    """The file of a package module (a package: its ``__init__.py``), None if there is none."""
    if name != PACKAGE and not name.startswith(PACKAGE + "."):
        return None
    base = PACKAGE_DIR.joinpath(*name.split(".")[1:])
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def _strip_docstrings(tree) -> None:
    import ast

    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]


_PARSED: dict = {}   # file -> (text key, imported package modules)


def _parse(path: Path):
    """(text key, the package files it imports) of a module's file. Parsing costs about 12 ms of
    CPU a module, so the pair is kept in the cache root beside numba's files, under the file's date
    (in ns) and size (numba's own stamp is the date in seconds and the size)."""
    import json
    import tempfile

    path = path.resolve()
    if path not in _PARSED:
        st = path.stat()
        stamp = [st.st_mtime_ns, st.st_size]
        memo = Path(cache_root()) / "keys" / f"{hashlib.sha1(str(path).encode()).hexdigest()}.json" \
            if cache_root() else None
        try:
            saved = json.loads(memo.read_text())
            if saved["stamp"] != stamp or saved["file"] != str(path) or saved["rules"] != KEY_RULES:
                raise ValueError("another version")
            text, files = saved["text"], set(map(Path, saved["files"]))
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            text, files = _parse_source(path)
            if memo is not None:
                try:
                    memo.parent.mkdir(exist_ok=True)
                    fd, tmp = tempfile.mkstemp(dir=memo.parent, suffix=".tmp")
                    with os.fdopen(fd, "w") as fh:
                        json.dump({"file": str(path), "stamp": stamp, "rules": KEY_RULES, "text": text,
                                   "files": sorted(map(str, files))}, fh)
                    os.replace(tmp, memo)
                except OSError:
                    pass
        # this module places the compiled code and compiles nothing: an edit to it keeps the cache
        _PARSED[path] = (text, {f for f in files if f != path and _module_name(f) != __name__})
    return _PARSED[path]


def _parse_source(path: Path):
    """(text key, the package files it imports)."""
    import ast

    tree = ast.parse(path.read_bytes(), filename=str(path))
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:
                sub = f"{target}.{a.name}"
                imported.add(sub if _module_file(sub) is not None else target)
        elif path.name == "__init__.py" and isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and node.value.isidentifier() and _module_file(f"{name}.{node.value}") is not None:
            # a package's __init__ may load its modules by name (core/__init__.py's lazy table)
            imported.add(f"{name}.{node.value}")
    files = {f.resolve() for f in map(_module_file, imported) if f is not None}
    _strip_docstrings(tree)
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest(), files


_KEYS: dict = {}


def module_key(path) -> str:
    """The key of a package module's file: its text key and those of every package module it
    imports, directly or not (16 hex digits)."""
    path = Path(path).resolve()
    if path not in _KEYS:
        seen, todo = {path}, [path]
        while todo:
            for dep in _parse(todo.pop())[1]:
                if dep not in seen:
                    seen.add(dep)
                    todo.append(dep)
        digest = hashlib.sha256()
        for f in sorted(seen):
            digest.update(f"{_module_name(f)}:{_parse(f)[0]}\n".encode())
        _KEYS[path] = digest.hexdigest()[:16]
    return _KEYS[path]


class ModuleLocator:
    """numba's cache locator for the package's functions (see the module's account): the
    directory ``<root>/<module>-<key>``, the key as the source stamp, no line number in the
    file names. Other files: None (numba's own locators, after this one)."""

    def __init__(self, py_func, py_file, name, key):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno   # numba's warnings read it
        self._key = key
        self._name = name
        self._ready = False
        self._cache_path = os.path.join(cache_root(), f"{name}-{key}")

    @classmethod
    def from_function(cls, py_func, py_file):
        root = cache_root()
        name = _module_name(Path(py_file)) if root and os.path.isfile(py_file) else None
        if name is None:
            return None
        try:
            self = cls(py_func, py_file, name, module_key(py_file))
            self.ensure_cache_path()
        except (OSError, SyntaxError, ValueError):
            return None
        return self

    def ensure_cache_path(self):
        """The directory made and writable (numba's own check), and touched as used, once a
        process; numba calls this again before it saves a function it has compiled, when the
        process says (once) that it is compiling."""
        if self._ready:
            if not _TOLD:
                _TOLD.append(self._name)
                print(f"tether_capture: compiling {self._name} (and whatever else this command uses that "
                      "is not in the cache for this version; `make setup` builds it all ahead)...", file=sys.stderr)
            return
        if self._cache_path not in _READY:
            import tempfile

            fresh = not os.path.isdir(self._cache_path)
            os.makedirs(self._cache_path, exist_ok=True)
            tempfile.TemporaryFile(dir=self._cache_path).close()
            os.utime(self._cache_path)    # used now (what prune() goes by)
            if fresh:
                path = Path(self._cache_path)
                prune(path.parent, path, pattern=f"{self._name}-*")
            _READY.add(self._cache_path)
        self._ready = True

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return self._key

    def get_disambiguator(self):
        return "m"


# --- the root, and numba told of the locator -----------------------------------------------
_ROOT: list = []
_TOLD: list = []    # the module of the first function this process compiled
_READY: set = set()  # the directories this process has made sure of


def compiled_in_this_process() -> bool:
    """Has this process compiled a function into the cache (not only loaded from it)? A timing
    taken across a first use that compiled counts the compile."""
    return bool(_TOLD)


def cache_root() -> str | None:
    return _ROOT[0] if _ROOT else None


def configure() -> str | None:
    from importlib.util import find_spec   # not `import numba` (nor importlib.metadata): a light command starts fast

    root = os.environ.get("NUMBA_CACHE_DIR")
    if not root:
        digest = hashlib.sha256()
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
        fresh = not target.is_dir()
        try:
            target.mkdir(parents=True, exist_ok=True)
            os.utime(target)     # used now (what prune() goes by)
        except OSError:
            return None   # numba falls back to its default locations
        if fresh:
            prune(target.parent, target)
        root = str(target)
    _ROOT[:] = [root]
    locators = os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES") or NUMBA_LOCATORS
    if LOCATOR not in locators:
        locators = f"{LOCATOR},{locators}"
    # numba reads both when first imported (child processes inherit them) and again when the
    # environment changes; imported before the core, it has read its configuration already
    os.environ["NUMBA_CACHE_DIR"] = root
    os.environ["NUMBA_CACHE_LOCATOR_CLASSES"] = locators
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.config.CACHE_DIR = root
        numba.config.CACHE_LOCATOR_CLASSES = locators
    return root


CACHE_DIR = configure()
