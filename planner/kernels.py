"""Compiled kernels: one source per kernel, ahead-of-time compiled where the set-up built it,
numba's JIT otherwise.

Every numba kernel in ``planner/`` is declared with this module's :func:`njit` (the options
of ``numba.njit``); a module writes ``import planner.kernels as nb`` and keeps
``@nb.njit(cache=True)``. What the decorator returns depends on what the set-up built:

- **No AOT build**, or ``HYBRID_PLANNER_KERNELS=jit`` in the environment: the numba
  dispatcher ``numba.njit(**options)(fn)`` itself, exactly as without this module (numba is
  imported with this module).
- **An AOT build** (``scripts/build_kernels.py``, run by ``scripts/setup.sh``; it compiles the
  kernels ``hybrid-planner run`` calls on the bundled scenarios, for the argument types it calls
  them with, with ``numba.pycc`` into the C extension ``planner/_aot_kernels*.so`` and writes
  ``planner/_aot_kernels.json``): a callable :class:`Kernel` that calls the compiled code when every
  argument has the compiled type exactly (an array's dtype, ndim, layout, writeability and
  alignment; a scalar's Python or NumPy type, as ``numba.typeof`` would type it), and the
  numba JIT of the same source otherwise. numba is imported only when a call needs the JIT,
  so a run whose kernels are all compiled never loads numba or llvmlite. A jitted function
anywhere (a test's own ``numba.njit`` helper included) may call a :class:`Kernel`: numba
types it as its dispatcher.

An export is used only while what it was compiled from is unchanged: the manifest keeps the
size, mtime and SHA-256 of the file of the kernel and of every kernel it calls (checked when
this module loads; a changed mtime alone re-hashes the file) and the values of the scalar
globals they read (checked when the kernel is declared). Otherwise that kernel JITs, and
:func:`aot_status` says why. The JIT fallback compiles a copy of the kernel's function whose
globals map every kernel of this registry to its numba dispatcher (so kernels calling
kernels compile), this module to ``numba`` (``nb.prange``) and the names a module registered
with :func:`numba_globals` (numba extensions such as intrinsics) to their values.

Example::

    import planner.kernels as nb

    @nb.njit(cache=False)
    def twice(x):
        return 2.0 * x

    assert twice(1.5) == 3.0
    assert aot_status()["mode"] in ("aot", "jit")
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import marshal
import os
import sys
import threading
import types
from collections.abc import Callable
from typing import Any

import numpy as np

#: Environment variable: ``jit`` never uses the AOT build (``auto``, the default, does).
MODE_ENV = "HYBRID_PLANNER_KERNELS"
#: Name of the compiled extension module and stem of its manifest, in ``planner/``.
AOT_NAME = "_aot_kernels"
_HERE = os.path.dirname(os.path.abspath(__file__))
_ROOT = os.path.dirname(_HERE)
MANIFEST_PATH = os.path.join(_HERE, AOT_NAME + ".json")
#: Manifest layout version (scripts/build_kernels.py writes it). 2: no export is compiled for
#: a literal (constant) argument; a format-1 build may hold one that passes for a plain
#: ``bool`` export and ignores the value passed, so it is not used.
MANIFEST_FORMAT = 2
#: the AOT wrappers' code objects (see :func:`wrapper_codes`), written by the build
WRAPPERS_PATH = os.path.join(_HERE, AOT_NAME + ".code")
#: njit options an AOT export may have (pycc compiles with numba's default flags).
AOT_OPTIONS = frozenset({"cache", "inline", "nogil"})

# numpy flag bits (``ndarray.flags.num``)
_C = 0x1
_F = 0x2
_ALIGNED = 0x100
_WRITEABLE = 0x400


def _file_digest(path: str) -> str:
    import hashlib  # only when a file's mtime moved: the import costs ~10 ms

    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def file_stamp(path: str) -> list[Any]:
    """``[size, mtime_ns, sha256]`` of a file (what the manifest keeps per source file)."""
    st = os.stat(path)
    return [st.st_size, st.st_mtime_ns, _file_digest(path)]


def _stamp_ok(path: str, stamp: list[Any]) -> bool:
    try:
        st = os.stat(path)
    except OSError:
        return False
    if st.st_size != stamp[0]:
        return False
    if st.st_mtime_ns == stamp[1]:
        return True
    return _file_digest(path) == stamp[2]


class _Aot:
    """The loaded AOT build: its extension module and its live exports by kernel key."""

    def __init__(self) -> None:
        self.module: Any = None
        self.exports: dict[str, list[dict[str, Any]]] = {}
        self.reason = ""
        self.stale: dict[str, str] = {}  # key -> why its export is not used
        self.used: set[str] = set()
        #: "kernel key\nwrapper source" -> its code object, from the build (compiling 52
        #: of them at import is ~50 ms of a cold start)
        self.codes: dict[str, types.CodeType] = {}
        self.compiled: dict[str, types.CodeType] = {}  # this process's wrappers
        self.cached = 0  # wrappers taken from ``codes``

    def load(self) -> None:
        if os.environ.get(MODE_ENV, "auto") == "jit":
            self.reason = f"{MODE_ENV}=jit"
            return
        try:
            with open(MANIFEST_PATH, encoding="utf-8") as f:
                man = json.load(f)
        except FileNotFoundError:
            self.reason = "no AOT build (run scripts/setup.sh or scripts/build_kernels.py)"
            return
        except (OSError, ValueError) as e:
            self.reason = f"unreadable {AOT_NAME}.json: {e}"
            return
        if not isinstance(man, dict) or man.get("format") != MANIFEST_FORMAT:
            self.reason = f"{AOT_NAME}.json has another format"
            return
        if man.get("numpy") != np.__version__:
            self.reason = f"built for numpy {man.get('numpy')}, running {np.__version__}"
            return
        path = os.path.join(_HERE, str(man.get("extension", "")))
        if not os.path.basename(path).endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES)):
            self.reason = "the AOT extension was built for another Python"
            return
        files_ok = {
            rel: _stamp_ok(os.path.join(_ROOT, rel), stamp)
            for rel, stamp in man.get("files", {}).items()
        }
        exports: dict[str, list[dict[str, Any]]] = {}
        for ex in man.get("exports", []):
            bad = [rel for rel in ex["files"] if not files_ok.get(rel, False)]
            if bad:
                self.stale[ex["key"]] = f"{bad[0]} changed since the AOT build"
                continue
            exports.setdefault(ex["key"], []).append(ex)
        if not exports:
            self.reason = "every AOT export is stale (sources changed since the build)"
            return
        try:
            spec = importlib.util.spec_from_file_location(AOT_NAME, path)
            if spec is None or spec.loader is None:
                raise ImportError(f"cannot load {path}")
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        except Exception as e:  # noqa: BLE001  (any load failure means: JIT)
            self.reason = f"the AOT extension does not load: {e}"
            return
        self.module = module
        self.exports = exports
        self.codes = _read_wrapper_codes(str(man.get("extension", "")))


def _read_wrapper_codes(extension: str) -> dict[str, types.CodeType]:
    """The wrapper code objects saved for this build and this Python ({} if none, or if
    the file is damaged: see :func:`decode_wrapper_codes`)."""
    try:
        with open(WRAPPERS_PATH, "rb") as f:
            blob = f.read()
    except OSError:
        return {}
    return decode_wrapper_codes(blob, extension)


def decode_wrapper_codes(blob: bytes, extension: str) -> dict[str, types.CodeType]:
    """The code objects in ``blob`` (what :func:`wrapper_codes` writes) when they were saved
    for the extension file ``extension`` by this Python, else {}: the blob starts with the
    SHA-256 of the rest, checked before anything is loaded, so a damaged file means
    "compile as before"."""
    try:
        digest, payload = blob[:32], blob[32:]
        if len(digest) != 32 or hashlib.sha256(payload).digest() != digest:
            return {}
        data = marshal.loads(payload)
    except Exception:  # noqa: BLE001  (an optional cache: anything wrong means compile)
        return {}
    if not (
        isinstance(data, dict)
        and data.get("magic") == importlib.util.MAGIC_NUMBER
        and data.get("extension") == extension
        and isinstance(data.get("codes"), dict)
    ):
        return {}
    return {
        k: v
        for k, v in data["codes"].items()
        if isinstance(k, str) and isinstance(v, types.CodeType)
    }


def wrapper_codes() -> bytes:
    """The code objects of the AOT wrappers this process built, for
    ``scripts/build_kernels.py`` to save next to the extension: a later process execs them
    instead of compiling each wrapper's generated source. Keyed by the kernel and that
    source, so a wrapper whose source differs (another export, a changed kernel) is
    compiled as before. The bytes are the SHA-256 of the marshal payload, then the payload."""
    extension = os.path.basename(str(getattr(_AOT.module, "__file__", "")))
    with _LOCK:
        codes = dict(_AOT.compiled)
    payload = marshal.dumps(
        {"magic": importlib.util.MAGIC_NUMBER, "extension": extension, "codes": codes}
    )
    return hashlib.sha256(payload).digest() + payload


_AOT = _Aot()
_AOT.load()
#: ``aot``: kernels with a live export call compiled code and numba loads on demand;
#: ``jit``: every kernel is a numba dispatcher (numba loads with this module).
MODE = "aot" if _AOT.module is not None else "jit"

_numba: Any = None
if MODE == "jit":
    import planner

    planner._preload_blas_module()
    import numba as _numba_module

    _numba = _numba_module
    prange: Any = _numba.prange
else:
    prange = range  # replaced by numba.prange in the globals the JIT fallback compiles with


class _Entry:
    __slots__ = ("dispatcher", "key", "module", "options", "public", "py_func")

    def __init__(self, py_func: Any, options: dict[str, Any]) -> None:
        self.py_func = py_func
        self.options = options
        self.module: str = py_func.__module__
        extra = sorted(k for k in options if k not in ("cache",))
        suffix = "".join(f"|{k}={options[k]!r}" for k in extra)
        self.key = f"{self.module}:{py_func.__qualname__}{suffix}"
        self.dispatcher: Any = None
        self.public: Any = None


_ENTRIES: list[_Entry] = []
_BY_ID: dict[int, _Entry] = {}
_GLOBALS: dict[str, dict[str, Any]] = {}  # module -> the globals its JIT copies use
_FACTORIES: dict[str, list[Callable[[], dict[str, Any]]]] = {}
_dirty = True
_LOCK = threading.RLock()
#: set by :func:`prefer_jit`: kernels declared from then on take the JIT path too
_PREFER_JIT = False


def registered() -> list[tuple[str, Any, Any]]:
    """``(key, py_func, public object)`` of every kernel declared so far."""
    return [(e.key, e.py_func, e.public) for e in _ENTRIES]


def aot_status() -> dict[str, Any]:
    """What the kernels run on: ``{"mode": "aot" | "jit", "reason": why not AOT (or "") ,
    "exports": live exported kernel keys, "used": keys whose declaration took the compiled
    code, "stale": {key: why its export is not used}, "wrappers_cached": how many of their
    wrappers came from the build's saved code objects instead of a compile}``."""
    return {
        "mode": MODE,
        "reason": _AOT.reason,
        "exports": sorted(_AOT.exports),
        "used": sorted(_AOT.used),
        "stale": dict(sorted(_AOT.stale.items())),
        "wrappers_cached": _AOT.cached,
        "numba_loaded": "numba" in sys.modules,
    }


def _load_numba() -> Any:
    global _numba
    if _numba is None:
        import planner

        planner._preload_blas_module()
        import numba

        _numba = numba
    return _numba


def _refresh() -> None:
    """(Re)build the globals of every module's JIT copies and make missing dispatchers."""
    global _dirty
    with _LOCK:
        _dirty = False  # first: a kernel declared meanwhile (an import it causes) sets it again
        _refresh_locked()


def _refresh_locked() -> None:
    nb = _load_numba()
    for e in list(_ENTRIES):
        if e.dispatcher is None:
            g = _GLOBALS.setdefault(e.module, {})
            f = e.py_func
            copy = types.FunctionType(f.__code__, g, f.__name__, f.__defaults__, f.__closure__)
            copy.__qualname__ = f.__qualname__
            copy.__module__ = f.__module__
            copy.__doc__ = f.__doc__
            copy.__kwdefaults__ = f.__kwdefaults__
            e.dispatcher = nb.njit(**e.options)(copy)
    me = sys.modules[__name__]
    for name, g in list(_GLOBALS.items()):
        mod = sys.modules.get(name)
        if mod is None:
            continue
        fresh = dict(vars(mod))
        for k, v in fresh.items():
            hit = _BY_ID.get(id(v))
            if hit is not None and hit.public is v:
                fresh[k] = hit.dispatcher
            elif v is me:
                fresh[k] = nb
            elif v is prange:
                fresh[k] = nb.prange
        for factory in _FACTORIES.get(name, ()):
            fresh.update(factory())
        g.update(fresh)  # never cleared: a compile in another thread may be reading it


def _jit(e: _Entry) -> Any:
    """The numba dispatcher of ``e`` (loads numba and builds the copies on first need)."""
    if _dirty or e.dispatcher is None:
        _refresh()
    return e.dispatcher


def numba_globals(module_globals: dict[str, Any], factory: Callable[[], dict[str, Any]]) -> None:
    """Names a module's kernels need that only exist with numba (intrinsics, numba
    internals): ``factory()`` returns them. In ``jit`` mode they are set in the module at
    once; in ``aot`` mode only the JIT copies get them, when numba loads."""
    global _dirty
    if MODE == "jit":
        module_globals.update(factory())
        return
    cached: dict[str, Any] = {}

    def once() -> dict[str, Any]:
        if not cached:
            cached.update(factory())
        return cached

    with _LOCK:
        _FACTORIES.setdefault(str(module_globals["__name__"]), []).append(once)
        _dirty = True


_NP_SCALARS: dict[str, tuple[type, ...]] = {
    "float64": (float, np.float64),
    "int64": (int, np.int64),
    "bool": (bool, np.bool_),
}


_PY_SCALAR = {"float64": "float", "int64": "int", "bool": "bool"}


def _arg_check(
    p: str, spec: list[Any], ns: dict[str, Any], tag: str, defs: list[str], same: list[str]
) -> str:
    """A Python expression that is true when argument ``p`` has the type ``spec`` (helper
    definitions it needs are appended to ``defs``, constants set in ``ns``; ``same``: the
    earlier arguments of the same type, checked before it)."""
    if spec[0] == "array":
        _, dtype, ndim, layout, readonly, aligned = spec
        ns[f"_dt{tag}"] = np.dtype(dtype)
        ns[f"_k{tag}"] = ns[f"_kd{tag}"] = None
        mask = _ALIGNED | _WRITEABLE | _C | (_F if layout != "C" else 0)
        want = (_ALIGNED if aligned else 0) | (0 if readonly else _WRITEABLE)
        want |= {"C": _C, "F": _F, "A": 0}[layout]
        if not aligned:
            mask &= ~_ALIGNED
        # The full check, and a cache of the last array that passed it (a strong reference,
        # so its id cannot be reused): the same array again only re-checks what can change
        # in place cheaply (ndim via .shape, dtype via .dtype).
        defs.append(
            f"def _full{tag}(p):\n"
            f"    global _k{tag}, _kd{tag}\n"
            f"    if (type(p) is _nd and (p.dtype is _dt{tag} or p.dtype == _dt{tag})\n"
            f"            and p.ndim == {int(ndim)} and (p.flags.num & {mask}) == {want}):\n"
            f"        _k{tag} = p\n"
            f"        _kd{tag} = p.dtype\n"
            f"        return True\n"
            f"    return False\n"
        )
        # an array passed again in this call (the same points twice, say) passes when it is
        # one of the earlier arguments of its type, which passed before it
        again = "".join(f"{p} is {q} or " for q in same)
        return (
            f"(({p} is _k{tag} and {p}.ndim == {int(ndim)} and {p}.dtype is _kd{tag}) "
            f"or {again}_full{tag}({p}))"
        )
    kinds = _NP_SCALARS.get(spec[1]) or (getattr(np, spec[1]),)
    ns[f"_st{tag}"] = kinds
    first = _PY_SCALAR.get(spec[1])
    if first:
        return f"(type({p}) is {first} or type({p}) in _st{tag})"
    return f"(type({p}) in _st{tag})"


def _aot_public(e: _Entry, exports: list[dict[str, Any]]) -> Any:
    """The function that calls the compiled code for matching arguments, else the JIT."""
    code = e.py_func.__code__
    params = list(code.co_varnames[: code.co_argcount])
    ns: dict[str, Any] = {"_nd": np.ndarray, "_jit": _jit, "_e": e}
    defs: list[str] = []
    body: list[str] = []
    arglist = ", ".join(params)
    for j, ex in enumerate(exports):
        fn = getattr(_AOT.module, ex["name"], None)
        if fn is None or len(ex["args"]) != len(params):
            continue
        ns[f"_aot{j}"] = fn
        conds = [
            _arg_check(p, spec, ns, f"{j}_{i}", defs, [
                q for q, s in zip(params[:i], ex["args"][:i], strict=True) if s == spec
            ])
            for i, (p, spec) in enumerate(zip(params, ex["args"], strict=True))
        ]  # fmt: skip
        body.append(f"    if {' and '.join(conds) or 'True'}:")
        body.append(f"        return _aot{j}({arglist})")
    body.append(f"    return _jit(_e)({arglist})")
    src = "\n".join([*defs, f"def {e.py_func.__name__}({arglist}):", *body]) + "\n"
    cache_key = f"{e.key}\n{src}"
    code = _AOT.codes.get(cache_key)
    if code is None:
        code = compile(src, f"<aot {e.key}>", "exec")
    else:
        _AOT.cached += 1
    _AOT.compiled[cache_key] = code
    exec(code, ns)  # noqa: S102
    return _kernel_object(e, ns[e.py_func.__name__])


class Kernel:
    """A declared kernel in ``aot`` mode: calling it runs its ``__call__`` (the AOT type
    checks, or the JIT). numba compiles a call to it from any jitted function as a call to
    its dispatcher (numba's ``typeof`` reads ``_numba_type_``)."""

    py_func: Any
    _entry: _Entry

    def __repr__(self) -> str:
        return f"<kernel {self._entry.key}>"

    @property
    def _numba_type_(self) -> Any:
        """What numba's ``typeof`` sees: the dispatcher of the JIT copy (loads numba)."""
        from numba.core import types as nt

        return nt.Dispatcher(_jit(self._entry))


def _kernel_object(e: _Entry, call: Any) -> Any:
    f = e.py_func
    cls = type(f.__name__, (Kernel,), {"__call__": staticmethod(call), "__doc__": f.__doc__})
    cls.__module__ = e.module
    cls.__qualname__ = f.__qualname__
    obj = cls()
    obj.__dict__.update(
        _entry=e, py_func=f, __wrapped__=f, __name__=f.__name__, __qualname__=f.__qualname__
    )
    return obj


def _jit_public(e: _Entry) -> Any:
    def call(*args: Any, **kwargs: Any) -> Any:
        d = _jit(e)
        if _PREFER_JIT:  # from now on numba's dispatcher directly, as prefer_jit does
            type(e.public).__call__ = staticmethod(d)
        return d(*args, **kwargs)

    return _kernel_object(e, call)


def _live_exports(e: _Entry) -> list[dict[str, Any]]:
    """The exports of ``e`` whose recorded globals still hold (checked at declaration)."""
    exports = _AOT.exports.get(e.key, [])
    if not exports or set(e.options) - AOT_OPTIONS:
        return []
    code = e.py_func.__code__
    if code.co_flags & (0x04 | 0x08) or e.py_func.__defaults__ or code.co_kwonlyargcount:
        return []
    for ex in exports:
        for modname, name, value in ex.get("globals", []):
            mod = sys.modules.get(modname)
            if mod is None or (modname == e.module and not hasattr(mod, name)):
                continue  # defined later in the kernel's own (stamped) file
            if repr(getattr(mod, name, None)) != value:
                _AOT.stale[e.key] = f"{modname}.{name} changed since the AOT build"
                return []
    return exports


def njit(*args: Any, **options: Any) -> Any:
    """``numba.njit`` for this project's kernels (see the module docstring): use as
    ``@njit(cache=True)``, ``@njit`` or ``njit(cache=True)(fn)``."""
    global _dirty
    if args and callable(args[0]) and not options:
        return njit()(args[0])
    if args:
        raise TypeError("planner.kernels.njit takes keyword options only")

    def decorate(fn: Any) -> Any:
        global _dirty
        e = _Entry(fn, options)
        # under the lock: a lazy import on one thread (the studio's server) may declare
        # kernels while another (the simulation) builds the JIT copies in _refresh or
        # calls prefer_jit (which must see this kernel, or this kernel its flag)
        with _LOCK:
            if MODE == "jit":
                e.dispatcher = e.public = _numba.njit(**options)(fn)
            else:
                exports = [] if _PREFER_JIT else _live_exports(e)
                if exports:
                    e.public = _aot_public(e, exports)
                    _AOT.used.add(e.key)
                else:
                    e.public = _jit_public(e)
            if MODE != "jit":
                _GLOBALS.setdefault(e.module, {})
                _dirty = True
            _ENTRIES.append(e)
            _BY_ID[id(e.public)] = e
        return e.public

    return decorate


def dispatcher_of(kernel: Any) -> Any:
    """The numba dispatcher behind a declared kernel (compiling through the JIT; loads numba)."""
    e = _BY_ID.get(id(kernel))
    if e is None or e.public is not kernel:
        raise ValueError(f"{kernel!r} is not a kernel declared with planner.kernels.njit")
    return e.dispatcher if MODE == "jit" else _jit(e)


def aot_function(kernel: Any) -> Any:
    """The compiled (AOT) function a declared kernel calls for its first export's argument
    types, or None when it has none."""
    e = _BY_ID.get(id(kernel))
    if e is None or MODE == "jit" or e.key not in _AOT.used:
        return None
    return getattr(_AOT.module, _AOT.exports[e.key][0]["name"])


def prefer_jit() -> None:
    """From now on every kernel calls its numba dispatcher, also where an AOT export exists.

    For long-running processes (sweep workers, benchmarks of the step): numba's dispatch
    checks argument types in C, the AOT path in Python (0.05-0.3 us per argument; a house
    step costs ~15 % more), so once a process runs for more than a few seconds the
    one-time numba start-up (~0.5 s of CPU) is the cheaper side. Results do not change (the
    AOT and JIT code are the same source; tests compare them bit for bit). No-op in ``jit``
    mode.

    Kernels declared later (a module imported after this call, as in a sweep worker that
    imports the navigation stack when its first task arrives) take the JIT path too."""
    global _PREFER_JIT
    if MODE == "jit":
        return
    with _LOCK:
        _PREFER_JIT = True
        for e in list(_ENTRIES):
            if e.key not in _AOT.used or not isinstance(e.public, Kernel):
                continue
            type(e.public).__call__ = staticmethod(_jit(e))  # type: ignore[method-assign]
            _AOT.used.discard(e.key)
