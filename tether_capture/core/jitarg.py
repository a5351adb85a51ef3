"""A compiled function as an argument of compiled code, that numba's cache can keep.

The solver seam (core/ode.py) hands the integrator the model's right-hand side as an
argument, so that one compiled DOP853 serves any model. numba specialises a function on
the type of each argument; passed as is, a jitted function's type is its dispatcher
object, which is different in every process, so an integrator compiled for it is never
found in the cache again (measured, numba 0.68: recompiled in every process), and a
compiled caller that passes it cannot be cached at all ("dynamic globals").

``CompiledFunction(fn)`` wraps the jitted ``fn`` in a numba type named after the function
(module and qualified name) and the key of the module defining it (its syntax tree and those
of the package modules it imports: core/_numba_cache.py): the same in every process until
that module or one it depends on changes in more than comments, so the specialised integrator is
cached like any other, and a compiled caller holding one as a global stays cacheable (the
value carries no data: what is called is fixed by the type). In compiled code
``call(fun, t, y, a, b, c, out)`` calls it; numba inlines the function where it is ``inline="always"``,
so passing the right-hand side in costs nothing against calling it by name.
"""
from __future__ import annotations

import hashlib
import importlib
import inspect
import types as pytypes
import warnings
from pathlib import Path

from numba import types
from numba.core.dispatcher import Dispatcher
from numba.core.errors import NumbaIRAssumptionWarning
from numba.core.imputils import lower_constant
from numba.extending import NativeValue, models, overload, register_model, typeof_impl, unbox


class CompiledFunction:
    """A numba-jitted function, passed to compiled code as a cache-stable argument."""

    def __init__(self, fn):
        if not hasattr(fn, "py_func"):
            raise TypeError(f"{fn!r} is not a numba-jitted function")
        self.fn = fn
        self.name = f"{fn.py_func.__module__}:{fn.py_func.__qualname__}"
        self.digest = _source_digest(fn.py_func)
        # its numba type, built once: numba types every argument of every call, and building
        # (interning) the type each time cost 2.5 us a call, 2 % of a flyby's integration
        self.numba_type = CompiledFunctionType(self.name, self.digest)
        _LIVE[self.name] = fn

    @property
    def py_func(self):
        """The Python source of the function (the scipy reference path calls this)."""
        return self.fn.py_func

    def __call__(self, *args):
        return self.fn(*args)

    def __repr__(self):
        return f"CompiledFunction({self.name})"


_LIVE: dict = {}


def _source_digest(py_func) -> str:
    """The key of the module defining the function (core/_numba_cache.py): part of its type, so
    that an integrator cached for it is not reused once that module, or one it imports, changes
    (numba checks only the integrator's own module). Outside the package: a hash of its file."""
    from . import _numba_cache

    try:
        path = inspect.getsourcefile(py_func)
        if path and _numba_cache._module_name(Path(path)) is not None:
            return _numba_cache.module_key(path)
        data = open(path, "rb").read() if path else py_func.__code__.co_code
    except (OSError, TypeError, SyntaxError):
        data = py_func.__code__.co_code
    return hashlib.sha256(data).hexdigest()[:16]


def _resolve(name: str):
    """The jitted function of a type: from this process's wrappers, else imported by name
    (a type read back from numba's cache in a process that has not made the wrapper yet)."""
    if name not in _LIVE:
        module, qualname = name.split(":")
        obj = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
        _LIVE[name] = obj
    return _LIVE[name]


class CompiledFunctionType(types.Opaque):
    """numba type of a CompiledFunction: identified by the function's name and its file's hash."""

    def __init__(self, name: str, digest: str):
        self.function_name = name
        self.digest = digest
        super().__init__(name=f"CompiledFunction({name}, {digest})")

    @property
    def key(self):
        return self.function_name, self.digest

    @property
    def dispatcher(self):
        return _resolve(self.function_name)


@typeof_impl.register(CompiledFunction)
def _typeof(val, c):
    return val.numba_type


register_model(CompiledFunctionType)(models.OpaqueModel)


@lower_constant(CompiledFunctionType)
def _constant(context, builder, ty, pyval):
    return context.get_dummy_value()


@unbox(CompiledFunctionType)
def _unbox(typ, obj, c):
    return NativeValue(c.context.get_dummy_value())


def call(fun, t, y, a, b, c, out):
    """``fun(t, y, a, b, c, out)`` for a CompiledFunction (the integrator's right-hand side
    signature: state, three data arguments, the derivative written into ``out``), in compiled
    code and in Python."""
    return fun(t, y, a, b, c, out)


def call_quantity(fun, q, t, y, a, b, c):
    """``fun(q, t, y, a, b, c)`` for a CompiledFunction (a scalar of the state, the extremum
    search's signature: quantity code, independent variable, state, three data arguments),
    in compiled code and in Python."""
    return fun(q, t, y, a, b, c)


# inlining the right-hand side inside the inlined ``call`` trips a pedantic check of numba's
# inliner (a renamed variable "not in scope"); the compiled code is right (the integrator gives
# the bits it gave with the right-hand side called by name: test/ros/test_golden_stream.py)
warnings.filterwarnings("ignore", message=r"variable '.*impl.*' is not in scope", category=NumbaIRAssumptionWarning)


def _inline_caller(params: str):
    """The typer of a ``call``-like function with these parameters (after ``fun``): its
    implementation calls ``fun``'s jitted function with them (inlined)."""
    def implementation(fun):
        if not isinstance(fun, CompiledFunctionType):
            return None
        # the function as a global of the implementation, not a closure variable: numba's inliner
        # warns about inlining a closure's free variable
        scope = {"fn": fun.dispatcher}
        exec(f"def impl(fun, {params}):\n    return fn({params})\n", scope)
        return scope["impl"]
    scope = {"implementation": implementation}
    exec(f"def typer(fun, {params}):\n    return implementation(fun)\n", scope)
    return scope["typer"]


overload(call, inline="always")(_inline_caller("t, y, a, b, c, out"))
overload(call_quantity, inline="always")(_inline_caller("q, t, y, a, b, c"))


def python_twin(fn):
    """The Python source of a compiled function, run by the interpreter: every compiled function
    it calls by name is replaced by its own twin as well (the scipy reference path integrates
    this, so that nothing of it runs compiled). A plain Python function comes back as it is."""
    fn = fn.fn if isinstance(fn, CompiledFunction) else fn
    if not isinstance(fn, Dispatcher):
        return fn
    py = fn.py_func
    twin = _TWINS.get(id(py))
    if twin is None:
        scope = dict(py.__globals__)
        twin = pytypes.FunctionType(py.__code__, scope, py.__name__, py.__defaults__, py.__closure__)
        _TWINS[id(py)] = twin
        for name, value in list(scope.items()):
            if isinstance(value, Dispatcher):
                scope[name] = python_twin(value)
    return twin


_TWINS: dict = {}
