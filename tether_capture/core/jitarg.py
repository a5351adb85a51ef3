"""Compiled functions as arguments of compiled code, that numba's cache can keep.

The solver seam (core/ode.py) hands the integrator the model's right-hand side as an
argument. numba specialises a function on the type of each argument; passed as is, a jitted
function's type is its dispatcher object, which is different in every process, so an
integrator compiled for it is never found in the cache again (measured, numba 0.68:
recompiled in every process), and a compiled caller that passes it cannot be cached at all
("dynamic globals"). Two wrappers give it a type that is the same in every process:

- ``RightHandSide(fn)``, a model's right-hand side ``fn(t, y, a, b, c, out)`` (``RHS_SIGNATURE``:
  float64 and five contiguous float64 vectors): passed as the address of its compiled code,
  with one numba type for every right-hand side, so that the integrator (core/dop853.py) and
  the compiled loops around it are compiled once for all models instead of once per model. In
  compiled code ``call(fun, t, y, a, b, c, out)`` calls it through that address, with numba's
  own calling convention (the call a jitted function makes to another, through a pointer). The
  address is that of a small entry compiled for ``fn`` (``_entry``) that takes each array as its
  data pointer and its length (12 arguments) and rebuilds the arrays (``numba.carray``) around
  ``fn``, inlined into it: passed as arrays, numba's convention spreads each of the five over seven
  arguments (38 a call, 16 calls a step), and that was most of what the call cost against the
  right-hand side inlined into the stage loop (measured in benchmarks/bench_core.py,
  docs/performance.md). ``fn`` is compiled with
  ``error_model="numpy"``, as the integrator runs it (a division by zero gives inf), and, where
  it calls nothing that allocates, without reference counting (``_nrt=False``: the flyby's
  right-hand sides, which were inlined into the integrator's loop compiled so).
- ``CompiledFunction(fn)``, any other signature (the searches' quantities): a numba type named
  after the function (module and qualified name) and the key of the module defining it (its
  syntax tree and those of the package modules it imports: core/_numba_cache.py), the same in
  every process until that module or one it depends on changes in more than comments. The
  caller is specialised to it and ``call_quantity(fun, q, t, y, a, b, c)`` calls it as if by name
  (inlined by numba where it is ``inline="always"``; else a call, which LLVM inlines where the
  function is small: in the searches eq (29), the reel rate and the length, not e2 nor the closed
  loop's law tension), so passing it in costs what calling it by name costs. A compiled caller
  holding one as a global stays cacheable (the value carries no data: what is called is fixed by
  the type).
"""
from __future__ import annotations

import hashlib
import importlib
import inspect
import types as pytypes
import warnings
from pathlib import Path

from numba import njit, types
from numba.core import cgutils
from numba.core.dispatcher import Dispatcher
from numba.core.errors import NumbaIRAssumptionWarning, TypingError
from numba.core.imputils import lower_constant
from numba.extending import NativeValue, intrinsic, models, overload, register_model, typeof_impl, unbox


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


# t, y, a, b, c, out: what every right-hand side takes (core/ode.py)
RHS_ARGUMENTS = (types.float64,) + (types.Array(types.float64, 1, "C"),) * 5
RHS_SIGNATURE = types.none(*RHS_ARGUMENTS)
# what the address takes (after the function's own placeholder): t, then each array's data and length
_POINTER = types.CPointer(types.float64)
ENTRY_ARGUMENTS = (types.float64,) + (_POINTER, types.intp) * 5


class RightHandSideType(types.Type):
    """numba type of every RightHandSide: the address of compiled code with RHS_SIGNATURE (not a
    types.Opaque: numba lowers an Opaque constant as a null pointer before any lower_constant)."""

    def __init__(self):
        super().__init__(name="RightHandSide")


RIGHT_HAND_SIDE = RightHandSideType()


class RightHandSide(CompiledFunction):
    """A model's right-hand side, passed to compiled code as the address of its compiled code
    (one type for all of them: the integrator is compiled once)."""

    def __init__(self, fn):
        if getattr(fn, "targetoptions", {}).get("error_model") != "numpy":
            raise TypeError(f"{fn!r}: a right-hand side is compiled with error_model='numpy' "
                            "(as the integrator runs it)")
        super().__init__(fn)
        # the function's own type (what its entry is specialised to); the wrapper's is RIGHT_HAND_SIDE
        self.function_type = self.numba_type
        self.numba_type = RIGHT_HAND_SIDE
        self._address = None
        _RIGHT_HAND_SIDES[self.name] = self

    def compile_result(self):
        """numba's compilation of the function's entry (``_entry`` specialised to it: the function
        inlined; from the cache if it is there)."""
        entry = _entry if self.fn.targetoptions.get("_nrt", True) is False else _entry_counted
        return entry.get_compile_result(types.none(self.function_type, *ENTRY_ARGUMENTS))

    @property
    def address(self) -> int:
        """The address of the function's compiled entry (numba's calling convention), compiled at
        first use."""
        if self._address is None:
            cres = self.compile_result()
            self._address = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
        return self._address

    def __repr__(self):
        return f"RightHandSide({self.name})"


_LIVE: dict = {}
_RIGHT_HAND_SIDES: dict = {}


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


register_model(RightHandSideType)(models.OpaqueModel)


@unbox(RightHandSideType)
def _unbox_address(typ, obj, c):
    """A RightHandSide from Python: its ``address`` (compiling the function at first use)."""
    addr = c.pyapi.object_getattr_string(obj, "address")
    failed = cgutils.is_null(c.builder, addr)
    ptr = cgutils.alloca_once_value(c.builder, cgutils.voidptr_t(None))
    with c.builder.if_then(c.builder.not_(failed), likely=True):
        c.builder.store(c.pyapi.long_as_voidptr(addr), ptr)
        c.pyapi.decref(addr)
    return NativeValue(c.builder.load(ptr), is_error=failed)


@lower_constant(RightHandSideType)
def _address_constant(context, builder, ty, pyval):
    """A RightHandSide named in compiled code: its address asked of ``address_of`` by name where the
    name is used (a call into Python under the GIL, about a microsecond), so that the compiled
    code holds no address of this process and stays cacheable."""
    pyapi = context.get_python_api(builder)
    gil = pyapi.gil_ensure()
    module = pyapi.import_module(context.insert_const_string(builder.module, __name__))
    lookup = pyapi.object_getattr_string(module, "address_of")
    name = pyapi.string_from_string(context.insert_const_string(builder.module, pyval.name))
    addr = pyapi.call_function_objargs(lookup, (name,))
    for obj in (name, lookup, module):
        pyapi.decref(obj)
    failed = cgutils.is_null(builder, addr)
    with builder.if_then(failed, likely=False):
        pyapi.gil_release(gil)
        context.call_conv.return_exc(builder)
    ptr = pyapi.long_as_voidptr(addr)
    pyapi.decref(addr)
    pyapi.gil_release(gil)
    return ptr


def address_of(name: str) -> int:
    """The address of the RightHandSide named ``module:qualname`` (its module imported if need be)."""
    if name not in _RIGHT_HAND_SIDES:
        _resolve(name)
    return _RIGHT_HAND_SIDES[name].address


@intrinsic
def _call_address(typingctx, fun, t, y, a, b, c, out):
    """``fun(t, y, a, b, c, out)`` through the address ``fun`` holds (numba's calling convention;
    an exception raised in it propagates)."""
    if not isinstance(fun, RightHandSideType):
        return None
    given = (t, y, a, b, c, out)
    if any(typingctx.can_convert(have, want) is None for have, want in zip(given, RHS_ARGUMENTS)):
        raise TypingError(f"a right-hand side takes {RHS_SIGNATURE.args}, not {given}")

    def codegen(context, builder, sig, args):
        vals = [context.cast(builder, v, have, want) for v, have, want in zip(args[1:], sig.args[1:], RHS_ARGUMENTS)]
        flat = [vals[0]]
        for v, ty in zip(vals[1:], RHS_ARGUMENTS[1:]):
            ary = context.make_array(ty)(context, builder, value=v)
            flat += [ary.data, cgutils.unpack_tuple(builder, ary.shape, 1)[0]]
        # the entry's own first parameter (the function's placeholder, a pointer nobody reads)
        argtys = (types.voidptr,) + ENTRY_ARGUMENTS
        fnty = context.call_conv.get_function_type(types.none, argtys)
        status, _ = context.call_conv.call_function(builder, builder.bitcast(args[0], fnty.as_pointer()), types.none,
                                                    argtys, [cgutils.voidptr_t(None)] + flat)
        with cgutils.if_unlikely(builder, status.is_error):
            context.call_conv.return_status_propagate(builder, status)
        return context.get_dummy_value()

    return types.none(fun, *given), codegen


def call(fun, t, y, a, b, c, out):
    """``fun(t, y, a, b, c, out)`` for a RightHandSide (the integrator's right-hand side
    signature: state, three data arguments, the derivative written into ``out``: through its
    address) or a CompiledFunction (inlined), in compiled code and in Python."""
    return fun(t, y, a, b, c, out)


def call_quantity(fun, q, t, y, a, b, c):
    """``fun(q, t, y, a, b, c)`` for a CompiledFunction (a scalar of the state, the extremum
    search's signature: quantity code, independent variable, state, three data arguments),
    in compiled code and in Python."""
    return fun(q, t, y, a, b, c)


# inlining the right-hand side inside the inlined ``call`` trips a pedantic check of numba's
# inliner (a renamed variable "not in scope"); the compiled code is right (the integrator gives
# the bits it gave with the right-hand side called by name: test/ros/test_golden_stream.py).
# numba highlights the message with terminal escapes ahead of its text, and a filter's message
# is matched from the start: the escapes are allowed before it.
warnings.filterwarnings("ignore", message=r"(\x1b\[[0-9;]*m)*variable '.*impl.*' is not in scope",
                        category=NumbaIRAssumptionWarning)


def _through_address(fun, t, y, a, b, c, out):
    return _call_address(fun, t, y, a, b, c, out)


def _inline_caller(params: str):
    """The typer of a ``call``-like function with these parameters (after ``fun``): for a
    RightHandSide the call through its address, else an implementation that calls ``fun``'s
    jitted function with them (inlined)."""
    def implementation(fun):
        if isinstance(fun, RightHandSideType) and params == "t, y, a, b, c, out":
            return _through_address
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


@intrinsic
def _vector_at(typingctx, data, n):
    """The contiguous float64 vector of ``n`` elements at ``data``, owning nothing (``numba.carray``
    without its call: a function that returns a new array does not compile without reference
    counting)."""
    if data != _POINTER:
        return None
    vector = types.Array(types.float64, 1, "C")

    def codegen(context, builder, sig, args):
        ary = context.make_array(vector)(context, builder)
        itemsize = context.get_constant(types.intp, 8)
        context.populate_array(ary, data=args[0], shape=[args[1]], strides=[itemsize], itemsize=itemsize,
                               meminfo=None)
        return ary._getvalue()

    return vector(data, types.intp), codegen


# compiled as the right-hand side it calls (which numba inlines into it): without reference
# counting, as the integrator's step loop, for one compiled so (the vectors own nothing); with it
# for one that allocates
@njit(cache=True, error_model="numpy", _nrt=False)
def _entry(fun, t, y, ny, a, na, b, nb, c, nc, out, nout):
    """What a RightHandSide's address calls: ``fun`` (a CompiledFunction, inlined) on the vectors
    rebuilt from their data pointers and lengths."""
    call(fun, t, _vector_at(y, ny), _vector_at(a, na), _vector_at(b, nb), _vector_at(c, nc),
         _vector_at(out, nout))


@njit(cache=True, error_model="numpy")
def _entry_counted(fun, t, y, ny, a, na, b, nb, c, nc, out, nout):
    """``_entry`` for a right-hand side compiled with reference counting (its body again: a call to
    ``_entry`` would compile the function inlined into it with ``_entry``'s options)."""
    call(fun, t, _vector_at(y, ny), _vector_at(a, na), _vector_at(b, nb), _vector_at(c, nc),
         _vector_at(out, nout))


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
