"""planner.kernels: the AOT build gives the JIT's results bit for bit, refuses what it was not
compiled for, and is dropped when its sources change; no module bypasses the registry."""

from __future__ import annotations

import ast
import copy
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import planner.kernels as K

ROOT = Path(__file__).resolve().parents[2]
HOUSE = ROOT / "maps" / "scenarios" / "house.yaml"
needs_aot = pytest.mark.skipif(
    K.MODE != "aot", reason=f"no AOT build in this checkout ({K.aot_status()['reason']})"
)


def test_no_module_imports_numba_at_module_level() -> None:
    """Kernels go through planner.kernels.njit, so the AOT build and its JIT fallback see
    them all (a direct ``numba.njit`` kernel calling a registered one would not compile in
    aot mode, and importing numba at module level undoes the cold start)."""
    bad = []
    for path in sorted((ROOT / "planner").rglob("*.py")):
        if path.name == "kernels.py" and path.parent.name == "planner":
            continue
        for node in ast.parse(path.read_text()).body:
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            if any(n == "numba" or n.startswith(("numba.", "llvmlite")) for n in names):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not bad, f"import planner.kernels as nb instead of numba in {bad}"


def test_source_stamps(tmp_path: Path) -> None:
    f = tmp_path / "k.py"
    f.write_text("x = 1\n")
    stamp = K.file_stamp(str(f))
    assert K._stamp_ok(str(f), stamp)
    os.utime(f, ns=(stamp[1] + 10**9, stamp[1] + 10**9))  # touched, same bytes: still valid
    assert K._stamp_ok(str(f), stamp)
    f.write_text("x = 2\n")  # same size, new bytes
    assert not K._stamp_ok(str(f), stamp)
    f.write_text("x = 10\n")
    assert not K._stamp_ok(str(f), stamp)
    assert not K._stamp_ok(str(tmp_path / "gone.py"), stamp)


def _same(a: Any, b: Any) -> bool:
    if (
        isinstance(a, tuple)
        and len(a) == 2
        and isinstance(a[0], np.ndarray)
        and isinstance(a[1], int)
        and isinstance(b, tuple)
        and len(b) == 2
    ):  # (buffer, n): an np.empty buffer of which only the first n entries are written
        return _same(a[1], b[1]) and _same(a[0][: a[1]], b[0][: b[1]])
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and np.array_equal(a, b, equal_nan=a.dtype.kind in "fc")
        )
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return type(a) is type(b) and a == b


def _record_calls(limit: int = 3) -> dict[str, list[tuple[Any, ...]]]:
    """Arguments (deep copies) of the first calls of every AOT kernel during a house run."""
    from planner.sim.scenario import load_scenario

    sc = load_scenario(HOUSE)
    sc.make_simulator(seed=sc.params.simulation.seed).step()  # imports every module it needs
    codes = {}
    for key, _, public in K.registered():
        if K.aot_function(public) is not None:
            codes[type(public).__call__.__code__] = (key, public)
    calls: dict[str, list[tuple[Any, ...]]] = {}

    def prof(frame: Any, event: str, arg: Any) -> None:
        if event != "call" or frame.f_code not in codes:
            return
        key, public = codes[frame.f_code]
        got = calls.setdefault(key, [])
        if len(got) < limit:
            n = frame.f_code.co_argcount
            names = frame.f_code.co_varnames[:n]
            got.append(tuple(copy.deepcopy(frame.f_locals[v]) for v in names))

    sys.setprofile(prof)
    try:
        sim = sc.make_simulator(seed=sc.params.simulation.seed)
        for _ in range(40):
            sim.step()
    finally:
        sys.setprofile(None)
    return calls


def _check_every_export() -> None:
    """Each compiled kernel, on the arguments the house run passes it, returns what numba's
    JIT of the same source returns and leaves its array arguments as the JIT does; and
    arguments the build did not compile for go to the JIT."""
    calls = _record_calls()
    publics = {key: public for key, _, public in K.registered()}
    # a house run calls a dozen or more exported kernels (the controller and the collision
    # prediction are one call each)
    assert len(calls) >= 12, sorted(calls)
    # the fused hot paths really run compiled: the local navigator's step (the controller's
    # geometry and command, the limits and the collision prediction in one call) and the
    # laser with its hits
    assert {"planner.navigation.local_step:local_step", "planner.sim.lidar:_scan_packed"} <= (
        set(calls)
    ), sorted(calls)
    for key, arg_sets in calls.items():
        aot = K.aot_function(publics[key])
        jit = K.dispatcher_of(publics[key])
        for args in arg_sets:
            a_args, j_args = copy.deepcopy(args), copy.deepcopy(args)
            got, want = aot(*a_args), jit(*j_args)
            assert _same(got, want), key
            assert all(map(_same, a_args, j_args)), f"{key} wrote its inputs differently"

    from planner.world.geometry import distance_to_cells

    assert K.aot_function(distance_to_cells) is not None
    rng = np.random.default_rng(3)
    wide = rng.random((30, 60)) < 0.1
    view = wide[:, ::2]  # not C-contiguous: the compiled code would read the wrong cells
    dense = np.ascontiguousarray(view)
    for fx, fy in rng.uniform(0, 30, size=(20, 2)):
        want = distance_to_cells(dense, float(fx), float(fy), 6)
        assert distance_to_cells(view, float(fx), float(fy), 6) == want
        as_u8 = dense.astype(np.uint8)  # another dtype, same itemsize as bool
        assert distance_to_cells(as_u8, float(fx), float(fy), 6) == want
        assert K.dispatcher_of(distance_to_cells)(dense, float(fx), float(fy), 6) == want


@needs_aot
def test_every_aot_kernel_equals_its_jit_bit_for_bit() -> None:
    """In a fresh process (another test of this session may have called prefer_jit)."""
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "import test_kernels; test_kernels._check_every_export()\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, cwd=ROOT, timeout=600)
    assert res.returncode == 0, res.stderr.decode()[-2000:]


#: bool arguments that choose which of the arrays passed the kernel reads and writes (the
#: open list, the jump tables): flipped, the kernel indexes the other one's empty arrays, out
#: of bounds on both builds. They keep their recorded values, from searches run both ways.
_LAYOUT_FLAGS = {
    "planner.planning.grid_search:_search_init": {"radix"},
    "planner.planning.grid_search:_search_run": {"jps", "radix"},
}
_NO = object()


def _as_spec(v: Any, spec: list[Any]) -> Any:
    """A copy of ``v`` of the manifest type ``spec`` (``_NO`` when it has another kind)."""
    if spec[0] == "array":
        _, dtype, ndim, layout, readonly, _ = spec
        if not isinstance(v, np.ndarray) or v.dtype != np.dtype(dtype) or v.ndim != ndim:
            return _NO
        a = np.array(v, order="F" if layout == "F" else "C")
        a.flags.writeable = not readonly
        return a
    if spec[1] == "bool":
        return bool(v) if isinstance(v, bool | np.bool_) else _NO
    if spec[1] == "int64":
        return int(v) if isinstance(v, int | np.integer) and not isinstance(v, bool) else _NO
    if isinstance(v, float | np.floating | int | np.integer) and not isinstance(v, bool):
        return float(v)
    return _NO


def _callees(py_func: Any, seen: set[str] | None = None) -> set[str]:
    """Keys of the kernels ``py_func`` calls, transitively."""
    seen = set() if seen is None else seen
    names, todo = set(), [py_func.__code__]
    while todo:
        c = todo.pop()
        names |= set(c.co_names)
        todo += [k for k in c.co_consts if isinstance(k, type(c))]
    for name in names:
        v = py_func.__globals__.get(name)
        if isinstance(v, K.Kernel) and v._entry.key not in seen:
            seen.add(v._entry.key)
            _callees(v.py_func, seen)
    return seen


def _record_bool_calls(keys: set[str]) -> dict[str, list[tuple[Any, ...]]]:
    """Real arguments of the kernels ``keys``: from Python calls in a house run, a few
    mapless-clutter steps (the obstacle layer) and grid searches with each open list, with
    and without jump points; then, for kernels only compiled code calls, from the recorded
    calls of their callers run as plain Python with every kernel replaced by a recorder that runs
    its Python too. Per kernel, the calls with new bool values, up to 4."""
    from planner.planning.grid_search import GridSearch
    from planner.sim.scenario import load_scenario

    calls: dict[str, list[tuple[Any, ...]]] = {}

    def keep(key: str, args: tuple[Any, ...]) -> None:
        got = calls.setdefault(key, [])
        flags = [bool(a) for a in args if isinstance(a, bool | np.bool_)]
        if len(got) < 4 and all(flags != [a for a in g if isinstance(a, bool)] for g in got):
            got.append(
                tuple(
                    _as_spec(a, ["array", str(a.dtype), a.ndim, "A", not a.flags.writeable, True])
                    if isinstance(a, np.ndarray)
                    else bool(a)
                    if isinstance(a, np.bool_)
                    else copy.deepcopy(a)
                    for a in args
                )
            )

    runs = [(load_scenario(ROOT / "maps" / "scenarios" / f"{n}.yaml"), steps)
            for n, steps in (("house", 40), ("mapless_clutter", 5))]  # fmt: skip
    for sc, _ in runs:
        sc.make_simulator(seed=sc.params.simulation.seed).step()  # imports what it needs
    codes = {}
    for key, _, public in K.registered():
        if K.aot_function(public) is not None:
            codes[type(public).__call__.__code__] = key

    def prof(frame: Any, event: str, arg: Any) -> None:
        if event == "call" and frame.f_code in codes:
            names = frame.f_code.co_varnames[: frame.f_code.co_argcount]
            keep(codes[frame.f_code], tuple(frame.f_locals[v] for v in names))

    free = np.ones((40, 50))
    free[10:30, 20] = -1.0
    sys.setprofile(prof)
    try:
        for sc, steps in runs:
            sim = sc.make_simulator(seed=sc.params.simulation.seed)
            for _ in range(steps):
                sim.step()
        for jps in (True, False):
            for open_list in ("radix", "binary"):
                for cut in (False, True):
                    gs = GridSearch(free.ravel(), width=50, height=40)
                    gs.search(5 * 50 + 3, 35 * 50 + 45, use_jps=jps, open_list=open_list,
                              allow_corner_cutting=cut)  # fmt: skip
    finally:
        sys.setprofile(None)

    # kernels only compiled code calls: run a recorded caller's Python
    entries = {key: public for key, _, public in K.registered()}
    missing = keys - set(calls)
    patched: list[tuple[dict[str, Any], str, Any]] = []

    def recorder(key: str, public: Any) -> Any:
        def call(*args: Any) -> Any:
            if key in missing:
                keep(key, args)
            return public.py_func(*args)

        return call

    reach = {key: _callees(entries[key].py_func) for key in calls}  # before the patch
    shims = {id(p): recorder(k, p) for k, p in entries.items()}
    for mod in list(sys.modules.values()):
        if getattr(mod, "__name__", "").startswith("planner."):
            g = vars(mod)
            for name, v in list(g.items()):
                if id(v) in shims and isinstance(v, K.Kernel):
                    patched.append((g, name, v))
                    g[name] = shims[id(v)]
    try:
        with np.errstate(all="ignore"):
            for key in sorted(calls):
                for args in calls[key] if reach[key] & missing else ():
                    entries[key].py_func(*copy.deepcopy(args))
    finally:
        for g, name, v in patched:
            g[name] = v
    return {k: v for k, v in calls.items() if k in keys}


def _check_bool_arguments() -> None:
    """Every AOT export with a bool argument, on real recorded arguments with each bool
    argument True and False (and as recorded), called compiled (the export itself and the
    kernel's AOT wrapper) and on numba's JIT: the same results and the same arrays after."""
    import importlib

    for mod in sorted({key.split(":")[0] for key in K._AOT.exports}):
        importlib.import_module(mod)
    publics = {key: public for key, _, public in K.registered()}
    exports = {
        key: [ex for ex in exs if ["scalar", "bool"] in ex["args"]]
        for key, exs in K._AOT.exports.items()
        if key in K._AOT.used
    }
    exports = {k: v for k, v in exports.items() if v}
    assert len(exports) >= 8, sorted(exports)  # the controller, the search, the sensors...
    calls = _record_bool_calls(set(exports))
    covered: dict[tuple[str, int], set[bool]] = {}
    bad = []
    for key, exs in exports.items():
        code = publics[key].py_func.__code__
        params = code.co_varnames[: code.co_argcount]
        jit = K.dispatcher_of(publics[key])
        for ex in exs:
            aot = getattr(K._AOT.module, ex["name"])
            bools = [i for i, s in enumerate(ex["args"]) if s == ["scalar", "bool"]]
            for rec in calls.get(key, []):
                args = [_as_spec(a, s) for a, s in zip(rec, ex["args"], strict=True)]
                if any(a is _NO for a in args):
                    continue
                variants = [args]
                for i in bools:
                    if params[i] not in _LAYOUT_FLAGS.get(key, ()):
                        variants += [[*args[:i], v, *args[i + 1 :]] for v in (True, False)]
                for var in variants:
                    copies = [copy.deepcopy(var) for _ in range(3)]
                    outs = [aot(*copies[0]), publics[key](*copies[1]), jit(*copies[2])]
                    for i in bools:
                        covered.setdefault((ex["name"], i), set()).add(var[i])
                    for side, out, cargs in (("export", outs[0], copies[0]),
                                             ("wrapper", outs[1], copies[1])):  # fmt: skip
                        same_args = all(map(_same, cargs, copies[2]))
                        if not (_same(out, outs[2]) and same_args):
                            flags = {params[i]: var[i] for i in bools}
                            bad.append(f"{key} ({ex['name']}, {side}) with {flags}")
    assert not bad, f"AOT != JIT: {bad[:10]} ({len(bad)} in all)"
    want = {(ex["name"], i) for exs in exports.values() for ex in exs
            for i, s in enumerate(ex["args"]) if s == ["scalar", "bool"]}  # fmt: skip
    short = sorted(f"{name} arg {i}" for name, i in want if covered.get((name, i)) != {True, False})
    assert not short, f"not compared with both True and False: {short}"


@needs_aot
def test_every_bool_argument_reads_the_same_true_and_false_on_both_paths() -> None:
    """A kernel's compiled code reads each bool argument as the JIT does, True and False
    (an export compiled for a constant once read has_remaining=False as True). In a fresh
    process, as the test above."""
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "import test_kernels; test_kernels._check_bool_arguments()\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, cwd=ROOT, timeout=600)
    assert res.returncode == 0, res.stderr.decode()[-3000:]


def test_the_build_leaves_out_literal_signatures() -> None:
    """numba compiles a kernel a jitted caller calls with a constant for that value
    (``Literal[bool](True)``); the build must not export it as a plain bool."""
    code = (
        "import sys; sys.path.insert(0, 'scripts')\n"
        "import numba, build_kernels as b\n"
        "from numba.core import types as t\n"
        "@numba.njit\n"
        "def inner(x, flag):\n"
        "    return x + 1.0 if flag else x - 1.0\n"
        "@numba.njit\n"
        "def outer(x):\n"
        "    return inner(x, True)\n"
        "outer(1.0); inner(1.0, False)\n"
        "specs = [[b._arg_spec(a) for a in sig] for sig in inner.signatures]\n"
        "assert specs == [[['scalar', 'float64'], None], [['scalar', 'float64'],"
        " ['scalar', 'bool']]], specs\n"
        "assert b._arg_spec(t.IntegerLiteral(3)) is None and b._arg_spec(t.int64)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=300)


@needs_aot
def test_prefer_jit_switches_every_kernel_and_changes_nothing() -> None:
    code = (
        "import numpy as np, planner.kernels as k\n"
        "from planner.world.geometry import distance_to_cells as d\n"
        "occ = np.random.default_rng(0).random((40, 40)) < 0.1\n"
        "before = [d(occ, x * 1.3, 20.5, 5) for x in range(30)]\n"
        "assert k.aot_status()['used'] and not k.aot_status()['numba_loaded']\n"
        "k.prefer_jit()\n"
        "assert k.aot_status()['used'] == [] and k.aot_status()['numba_loaded']\n"
        "assert before == [d(occ, x * 1.3, 20.5, 5) for x in range(30)]\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=300)


@needs_aot
def test_the_wrappers_come_from_the_build_and_act_as_compiled_ones() -> None:
    """The build saved every AOT wrapper's code object: a fresh process running the house
    compiles none of them, and its results equal the JIT's (the same run on numba)."""
    if not Path(K.WRAPPERS_PATH).exists():
        pytest.skip("this build saved no wrappers")
    code = (
        "import io, contextlib, json, sys, planner.kernels as k\n"
        "from planner.cli.main import main\n"
        "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
        "    main(['run', 'maps/scenarios/house.yaml'])\n"
        "st = k.aot_status()\n"
        "print(json.dumps([st['wrappers_cached'], len(st['used']), out.getvalue()]))\n"
    )
    got = {}
    for mode in ("auto", "jit"):
        env = dict(os.environ, **{K.MODE_ENV: mode})
        res = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, cwd=ROOT, env=env, timeout=600
        )
        assert res.returncode == 0, res.stderr.decode()[-2000:]
        got[mode] = json.loads(res.stdout)
    cached, used, text = got["auto"]
    assert used > 20 and cached == used
    assert got["jit"][:2] == [0, 0]
    assert text == got["jit"][2] and "reached" in text


def test_unusable_saved_wrappers_are_ignored(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hashlib
    import importlib.util
    import marshal

    def saved(magic: bytes, ext: str, codes: Any) -> bytes:
        payload = marshal.dumps({"magic": magic, "extension": ext, "codes": codes})
        return hashlib.sha256(payload).digest() + payload

    path = tmp_path / "w.code"
    monkeypatch.setattr(K, "WRAPPERS_PATH", str(path))
    assert K._read_wrapper_codes("x.so") == {}  # missing
    path.write_bytes(b"\x00garbage")
    assert K._read_wrapper_codes("x.so") == {}
    good = {"k\nsrc": compile("def f(): return 1", "<t>", "exec")}
    magic = importlib.util.MAGIC_NUMBER
    for m, ext in ((b"????", "x.so"), (magic, "other.so")):
        path.write_bytes(saved(m, ext, good))
        assert K._read_wrapper_codes("x.so") == {}  # another Python, another build
    blob = saved(magic, "x.so", good)
    path.write_bytes(blob)
    assert K._read_wrapper_codes("x.so") == good
    # any damage after the digest (one flipped byte, a cut) is refused before loading
    for bad in (blob[:40] + bytes([blob[40] ^ 0xFF]) + blob[41:], blob[:-7], blob[32:]):
        path.write_bytes(bad)
        assert K._read_wrapper_codes("x.so") == {}


@needs_aot
def test_prefer_jit_also_covers_kernels_declared_after_it() -> None:
    """A sweep worker calls prefer_jit before its first task imports the navigation stack:
    the kernels those imports declare must run on numba's dispatcher too, not the AOT path
    with its per-argument Python checks."""
    code = (
        "import sys, numpy as np, planner.kernels as k\n"
        "assert 'planner.world.geometry' not in sys.modules\n"
        "k.prefer_jit()\n"
        "from planner.world.geometry import distance_to_cells as d\n"
        "assert k.aot_status()['used'] == [], k.aot_status()['used']\n"
        "assert k.aot_function(d) is None\n"
        "occ = np.random.default_rng(0).random((40, 40)) < 0.1\n"
        "got = [d(occ, x * 1.3, 20.5, 5) for x in range(30)]\n"
        "assert type(d).__call__ is k.dispatcher_of(d)  # the dispatcher itself, no wrapper\n"
        "assert got == [k.dispatcher_of(d).py_func(occ, x * 1.3, 20.5, 5) for x in range(30)]\n"
        "from planner.tuning.navbench import make_cases, run_case\n"
        "run_case(make_cases(['barn'], modes=['mapless'], speeds=[0.5], fixes=[True], worlds=1,"
        " seed=0)[0])\n"
        "assert k.aot_status()['used'] == [], k.aot_status()['used']\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=300)


@pytest.mark.slow
@needs_aot
@pytest.mark.parametrize("scenario", ["house", "dynamic_corridor", "unmapped_box"])
def test_run_prints_and_writes_the_same_on_both_paths(scenario: str, tmp_path: Path) -> None:
    path = ROOT / "maps" / "scenarios" / f"{scenario}.yaml"
    if not path.exists():
        pytest.skip(f"{path.name} is not bundled")
    out = {}
    for mode in ("auto", "jit"):
        env = dict(os.environ, **{K.MODE_ENV: mode})
        js = tmp_path / f"{mode}.json"
        cmd = [sys.executable, "-m", "planner.cli.main", "run", str(path), "--json", str(js)]
        res = subprocess.run(cmd, capture_output=True, cwd=ROOT, env=env, timeout=600)
        assert res.returncode in (0, 1), res.stderr.decode()[-500:]
        out[mode] = (res.stdout, js.read_bytes())
    assert out["auto"] == out["jit"]
    assert json.loads(out["auto"][1])  # a real metrics file


def test_status_names_the_mode() -> None:
    st = K.aot_status()
    assert st["mode"] in ("aot", "jit")
    assert (st["mode"] == "jit") == bool(st["reason"])


def _fresh_wrapper(kernel: Any) -> Any:
    """A new AOT wrapper of ``kernel`` (its argument checks, then the compiled code or the
    JIT), whatever an earlier test did to the kernel (``prefer_jit`` replaces its call)."""
    e = K._BY_ID[id(kernel)]
    exports = K._live_exports(e)
    assert exports, e.key
    return K._aot_public(e, exports)


@needs_aot
def test_an_array_passed_twice_is_checked_once_and_only_against_its_own_type() -> None:
    """A wrapper lets an array through without its full check when it is an earlier
    argument of the same compiled type (the same points twice); an array that only looks
    alike, or the same array where another type is compiled, still goes to the JIT."""
    from planner.control.path_tracker import _points_near_ahead
    from planner.world.geometry import any_point_near_polyline

    near = _fresh_wrapper(any_point_near_polyline)
    jit = K.dispatcher_of(any_point_near_polyline)
    rng = np.random.default_rng(5)
    for _ in range(40):
        pts = rng.uniform(0.0, 4.0, size=(int(rng.integers(1, 12)), 2))
        wide = rng.uniform(0.0, 4.0, size=(int(rng.integers(2, 9)), 4))
        line = wide[:, ::2]  # (K, 2) float64 but not C-contiguous
        r = float(rng.uniform(0.0, 0.6))
        assert near(pts, pts, r) == jit(pts, pts, r)
        # after the same array twice, another one of the same shape but another layout
        assert near(pts, line, r) == jit(pts, np.ascontiguousarray(line), r)
    path = np.cumsum(rng.uniform(0.1, 0.5, size=(6, 2)), axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    ahead = _fresh_wrapper(_points_near_ahead)
    ahead(path, s, 0.0, 1.0, path, 0.2)  # path twice, both as (K, 2): compiled
    with pytest.raises(Exception, match="(?i)typ|ndim|dimension"):
        # the (K, 2) path where the (K,) arc lengths go: not let through as the path is
        ahead(path, path, 0.0, 1.0, path, 0.2)
