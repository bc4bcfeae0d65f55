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
    # the two fused hot paths really run compiled (the controller's step: its geometry and
    # its command in one call)
    assert {"planner.control.collision:_predict", "planner.control.command_step:guard_step"} <= set(
        calls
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
