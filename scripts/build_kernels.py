"""Ahead-of-time compile the kernels ``hybrid-planner run`` needs, so its cold start skips numba.

    .venv/bin/python scripts/build_kernels.py            # build if anything changed
    .venv/bin/python scripts/build_kernels.py --force    # build anyway
    .venv/bin/python scripts/build_kernels.py --status   # what the kernels run on now

``scripts/setup.sh`` runs it. Steps:

1. Run each scenario (default: every bundled ``maps/scenarios/*.yaml``) headless with
   every kernel on numba's JIT (``HYBRID_PLANNER_KERNELS=jit``) and record, for each kernel
   declared with :func:`planner.kernels.njit`, the argument types it was called with. The
   run path is thus the profile: no list of signatures is kept by hand, and one source
   serves both paths. Signatures with a literal argument (numba's specialisation of a
   kernel a jitted caller calls with a constant) are left out: no Python call has them.
2. Compile those (kernel, types) pairs with ``numba.pycc`` (the kernels they call are
   compiled in) into ``planner/_aot_kernels<ext suffix>``, for this machine's CPU.
3. Write ``planner/_aot_kernels.json``: per export its kernel, argument types, the files of
   the kernel and of every kernel it calls (size, mtime, SHA-256) and the scalar globals they
   read; :mod:`planner.kernels` uses an export only while all of that still holds.

Failure never breaks the project: the outputs are removed, a one-line note says the kernels
will JIT-compile on first use (as without a build), and the exit status is 0 (1 with
``--strict``).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import io
import json
import os
import shutil
import sys
import tempfile
import time
import types
import warnings
from pathlib import Path
from typing import Any

import numpy as np

os.environ["HYBRID_PLANNER_KERNELS"] = "jit"  # before anything imports planner.kernels
# The profile compiles every kernel afresh, in a cache of its own: a kernel numba loads from
# its on-disk cache does not compile the kernels it calls, so they would not be recorded (a
# rebuild on a warm cache exported 33 signatures where a fresh clone exports 59).
_PROFILE_CACHE = tempfile.mkdtemp(prefix="aot-profile-numba-")
os.environ["NUMBA_CACHE_DIR"] = _PROFILE_CACHE
atexit.register(shutil.rmtree, _PROFILE_CACHE, True)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planner import kernels  # noqa: E402
from planner.fileio import write_bytes_atomic, write_text_atomic  # noqa: E402

if not Path(kernels.__file__).resolve().is_relative_to(ROOT):
    sys.exit(f"build_kernels.py: planner is imported from {kernels.__file__}, not {ROOT}")

#: The profile: every bundled scenario, so ``run`` on any of them starts without numba.
DEFAULT_SCENARIOS = tuple(
    str(p.relative_to(ROOT)) for p in sorted((ROOT / "maps" / "scenarios").glob("*.yaml"))
)


def _rel(path: str) -> str:
    return os.path.relpath(os.path.abspath(path), ROOT)


def _names(code: types.CodeType) -> set[str]:
    out = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            out |= _names(c)
    return out


def _closure(py_func: Any) -> tuple[set[str], list[list[str]]]:
    """Files of ``py_func``, of every dispatcher it calls (transitively) and of the modules
    holding the global arrays and tuples they read, and the scalar globals they read as
    ``[module, name, repr]``."""
    from numba.core.dispatcher import Dispatcher

    files: set[str] = set()
    consts: dict[tuple[str, str], str] = {}
    seen: set[int] = set()
    todo = [py_func]
    while todo:
        f = todo.pop()
        if id(f) in seen:
            continue
        seen.add(id(f))
        files.add(_rel(f.__code__.co_filename))
        g = f.__globals__
        names = _names(f.__code__)
        for name in names:
            if name not in g:
                continue
            v = g[name]
            if isinstance(v, Dispatcher):
                todo.append(v.py_func)
            elif isinstance(v, types.ModuleType):
                for attr in names:
                    w = getattr(v, attr, None)
                    if isinstance(w, Dispatcher):
                        todo.append(w.py_func)
            elif isinstance(v, bool | int | float) and not isinstance(v, type):
                consts[(f.__module__, name)] = repr(v)
            elif isinstance(v, np.ndarray | tuple):
                # numba freezes global arrays and tuples into the code: depend on the file
                # of every planner module that holds this object (its definer among them)
                for mod in list(sys.modules.values()):
                    mname = getattr(mod, "__name__", "")
                    path = getattr(mod, "__file__", None)
                    if mname.startswith("planner") and path and vars(mod).get(name) is v:
                        files.add(_rel(path))
    return files, [[m, n, r] for (m, n), r in sorted(consts.items())]


def _arg_spec(t: Any) -> list[Any] | None:
    """The manifest's form of a numba argument type, or None when it cannot be exported."""
    from numba.core import types as nt

    if isinstance(t, nt.Literal):
        # A kernel called from a jitted caller with a constant (``f(x, True)``) gets a
        # specialisation for that value (``Literal[bool](True)``): its compiled code ignores
        # the argument. Exported as a plain ``bool`` it would take every Python call, False
        # included (a ``has_remaining=False`` read as True). A Python call never types an
        # argument as a literal, so such a signature is never the profile's Python call.
        return None
    if isinstance(t, nt.Array):
        if not isinstance(t.dtype, nt.Number | nt.Boolean):
            return None
        return ["array", str(t.dtype), t.ndim, t.layout, not t.mutable, bool(t.aligned)]
    if isinstance(t, nt.Boolean):
        return ["scalar", "bool"]
    if isinstance(t, nt.Integer | nt.Float):
        return ["scalar", str(t)]
    return None


def _record(scenarios: list[str]) -> list[dict[str, Any]]:
    """Run the scenarios on the JIT and list the (kernel, argument types) they called."""
    from planner.cli.main import main as cli_main

    for sc in scenarios:
        with contextlib.redirect_stdout(io.StringIO()):
            status = cli_main(["run", str(ROOT / sc)])
        if status not in (0, 1):
            raise RuntimeError(f"hybrid-planner run {sc} failed (exit {status})")
    todo: list[dict[str, Any]] = []
    for i, (key, py_func, disp) in enumerate(kernels.registered()):
        opts = getattr(disp, "targetoptions", {})
        if set(opts) - kernels.AOT_OPTIONS - {"nopython", "boundscheck"}:
            continue
        if opts.get("boundscheck"):
            continue
        for j, sig in enumerate(disp.signatures):
            specs = [_arg_spec(t) for t in sig]
            if any(s is None for s in specs):
                continue
            cres = disp.overloads[sig]
            files, consts = _closure(py_func)
            todo.append(
                {
                    "key": key,
                    "name": f"k{i}_{j}",
                    "args": specs,
                    "files": sorted(files),
                    "globals": consts,
                    "_sig": cres.signature,
                    "_func": py_func,
                }
            )
    return todo


def _compile(todo: list[dict[str, Any]], out_dir: Path) -> Path:
    import llvmlite.binding as llvm

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import numba.pycc.compiler as pycc_compiler
        from numba.pycc import CC

    # pycc passes one Flags object to every export's compile and the first compile changes
    # it (the next kernel then fails to unify two integer literals): give each its own copy.
    shared = pycc_compiler.compile_extra
    if not getattr(shared, "_copies_flags", False):

        def compile_extra(*args: Any, **kw: Any) -> Any:
            a = list(args)
            a[5] = a[5].copy()
            return shared(*a, **kw)

        compile_extra._copies_flags = True  # type: ignore[attr-defined]
        pycc_compiler.compile_extra = compile_extra

    cc = CC(kernels.AOT_NAME)
    # numpy's headers before the interpreter's: Debian's python3.11 include directory holds
    # a numpy/ link to the system numpy's (1.x) headers, which would shadow the venv's
    # numpy and give an extension that does not import ("numpy.core.multiarray failed")
    toolchain = cc._toolchain
    py_dirs = toolchain.get_python_include_dirs
    toolchain.get_python_include_dirs = lambda: [np.get_include(), *py_dirs()]
    cc.output_dir = str(out_dir)
    cc.target_cpu = llvm.get_host_cpu_name()
    cc.verbose = False
    for ex in todo:
        cc.export(ex["name"], ex["_sig"])(ex["_func"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cc.compile()
    built = [p for p in out_dir.iterdir() if p.name.startswith(kernels.AOT_NAME + ".")]
    if len(built) != 1:
        raise RuntimeError(f"pycc produced {[p.name for p in built]}")
    return built[0]


_WRAPPERS_CODE = """
import importlib, json, sys
import planner.kernels as k
man = json.load(open(k.MANIFEST_PATH, encoding="utf-8"))
for mod in sorted({ex["key"].split(":")[0] for ex in man["exports"]}):
    importlib.import_module(mod)
if k.MODE != "aot" or not k.aot_status()["used"]:
    sys.exit("the AOT build does not load: " + k.aot_status()["reason"])
sys.stdout.buffer.write(k.wrapper_codes())
"""


def _save_wrappers() -> int:
    """Import every module with an export in a fresh process on the new build and save the
    code objects of its AOT wrappers (``planner/_aot_kernels.code``): a cold start then
    execs them instead of compiling each one. Returns how many were saved."""
    import subprocess

    env = {k: v for k, v in os.environ.items() if k != kernels.MODE_ENV}
    res = subprocess.run(
        [sys.executable, "-c", _WRAPPERS_CODE], capture_output=True, env=env, cwd=ROOT
    )
    if res.returncode != 0:
        err = res.stderr.decode(errors="replace").strip().splitlines()
        raise RuntimeError(err[-1] if err else f"exit {res.returncode}")
    extension = str(json.loads(Path(kernels.MANIFEST_PATH).read_text())["extension"])
    codes = kernels.decode_wrapper_codes(res.stdout, extension)
    if not codes:
        raise RuntimeError("the wrapper dump is not what planner.kernels.wrapper_codes writes")
    write_bytes_atomic(kernels.WRAPPERS_PATH, res.stdout)
    return len(codes)


def _up_to_date() -> bool:
    """The manifest matches every planner source file and this numpy."""
    import numpy as np

    try:
        man = json.loads(Path(kernels.MANIFEST_PATH).read_text())
    except (OSError, ValueError):
        return False
    if man.get("format") != kernels.MANIFEST_FORMAT or man.get("numpy") != np.__version__:
        return False
    if not (ROOT / "planner" / str(man.get("extension", "?"))).exists():
        return False
    tree = man.get("tree", {})
    now = {_rel(str(p)) for p in (ROOT / "planner").rglob("*.py")}
    if set(tree) != now:
        return False
    return all(kernels._stamp_ok(str(ROOT / rel), st) for rel, st in tree.items())


def _remove_outputs() -> None:
    Path(kernels.MANIFEST_PATH).unlink(missing_ok=True)
    for p in (ROOT / "planner").glob(kernels.AOT_NAME + ".*"):
        if p.suffix != ".json":
            p.unlink(missing_ok=True)


def build(scenarios: list[str]) -> dict[str, Any]:
    import numpy as np

    t0 = time.perf_counter()
    todo = _record(scenarios)
    if not todo:
        raise RuntimeError("the scenarios called no exportable kernel")
    t1 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="aot-kernels-"))
    try:
        built = _compile(todo, tmp)
        files = sorted({rel for ex in todo for rel in ex["files"]})
        manifest = {
            "format": kernels.MANIFEST_FORMAT,
            "numpy": np.__version__,
            "extension": built.name,
            "scenarios": scenarios,
            "files": {rel: kernels.file_stamp(str(ROOT / rel)) for rel in files},
            "tree": {
                _rel(str(p)): kernels.file_stamp(str(p))
                for p in sorted((ROOT / "planner").rglob("*.py"))
            },
            "exports": [{k: v for k, v in ex.items() if not k.startswith("_")} for ex in todo],
        }
        _remove_outputs()  # no process may pair the old manifest with the new extension
        final = ROOT / "planner" / built.name
        shutil.copyfile(built, str(final) + ".tmp")
        os.replace(str(final) + ".tmp", final)
        write_text_atomic(kernels.MANIFEST_PATH, json.dumps(manifest, indent=1) + "\n")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    try:
        wrappers = _save_wrappers()
    except Exception as e:  # noqa: BLE001  (optional: without them a cold start compiles them)
        print(f"note: could not save the AOT wrappers ({type(e).__name__}: {e})", file=sys.stderr)
        wrappers = 0
    return {
        "exports": len(todo),
        "kernels": len({ex["key"] for ex in todo}),
        "wrappers": wrappers,
        "record_s": t1 - t0,
        "compile_s": time.perf_counter() - t1,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--force", action="store_true", help="build even when up to date")
    ap.add_argument("--strict", action="store_true", help="exit 1 when the build fails")
    ap.add_argument("--status", action="store_true", help="print what the kernels run on")
    ap.add_argument(
        "--scenario",
        action="append",
        help="scenario whose kernels to compile (repeatable; default: every bundled one)",
    )
    args = ap.parse_args(argv)
    if args.status:
        import subprocess

        env = {k: v for k, v in os.environ.items() if k != "HYBRID_PLANNER_KERNELS"}
        code = "import json, planner.kernels as k; print(json.dumps(k.aot_status(), indent=1))"
        return subprocess.call([sys.executable, "-c", code], env=env, cwd=ROOT)
    if not args.force and _up_to_date():
        if not Path(kernels.WRAPPERS_PATH).exists():  # a build from before the saved wrappers
            try:
                print(f"AOT kernels: up to date; saved {_save_wrappers()} wrappers")
            except Exception as e:  # noqa: BLE001  (without them a cold start compiles them)
                print(f"note: could not save the AOT wrappers ({type(e).__name__}: {e})")
            return 0
        print("AOT kernels: up to date")
        return 0
    try:
        info = build(list(args.scenario or DEFAULT_SCENARIOS))
    except Exception as e:  # noqa: BLE001  (any failure: the project still runs on the JIT)
        _remove_outputs()
        msg = [ln for ln in str(e).strip().splitlines() if ln.strip()][:1] or [""]
        print(
            f"note: the AOT kernel build failed ({type(e).__name__}: {msg[0][:200]}); "
            "the kernels JIT-compile on first use instead (slower cold start)",
            file=sys.stderr,
        )
        return 1 if args.strict else 0
    print(
        f"AOT kernels: {info['kernels']} kernels ({info['exports']} signatures) compiled "
        f"into planner/{kernels.AOT_NAME} (profile {info['record_s']:.0f} s, "
        f"compile {info['compile_s']:.0f} s); {info['wrappers']} wrappers saved"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
