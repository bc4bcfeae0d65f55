"""Hybrid Planner Studio's headless core, importable without viser or any UI package.

Layered subpackages, lowest first; a module imports only from lower layers (and its own
package), which ``tests/planner/test_layer_rule.py`` checks on the source:

-1. ``kernels``: the registry every numba kernel is declared with (AOT build or JIT)
0. ``errors``, ``fileio``, ``types``: named exceptions, atomic writes, poses/twists/scans
1. ``config``: the parameter tree, its names and YAML layouts
2. ``world``: grid, distance transform, costmaps, obstacles, map files, generated maps
3. ``planning`` (global planner, grid search kernel) and ``control`` (APF, controller,
   checkers, kinematic limits), independent of each other
4. ``navigation``: the one navigation core the simulator and the ROS nodes both run
5. ``sim``: simulated laser and robot, simulator, runner thread, scenarios, metrics
6. ``tuning`` (sweeps), ``bag`` (record, analyse), ``bench`` (benchmarks)
7. ``ros1``: the ROS 1 adapters (nothing below imports them)
8. ``cli``: the ``hybrid-planner`` command
"""

__version__ = "0.1.0"


def _preload_blas_module() -> None:
    """Load ``scipy.linalg.cython_blas`` by itself, before numba looks for it (called by
    :mod:`planner.kernels` just before it imports numba).

    numba's first compile or cached-kernel load imports ``numba.np.arraymath``, which
    checks that a BLAS is available with ``import scipy.linalg.cython_blas``. That import
    runs ``scipy.linalg/__init__`` (array-API shims that touch every numpy submodule, f2py
    included): ~0.2 s of CPU at every cold start, for a module no kernel here uses. The
    extension module itself needs none of that, so it is loaded under its own name from
    its file: numba's check (and any later ``import scipy.linalg``) finds the same module
    in ``sys.modules``. Without scipy, or once scipy.linalg is loaded, nothing happens.
    """
    import sys

    name = "scipy.linalg.cython_blas"
    if name in sys.modules or "scipy.linalg" in sys.modules:
        return
    import importlib.machinery
    import importlib.util
    import os

    try:
        spec = importlib.util.find_spec("scipy")
    except ImportError:
        return
    if spec is None or not spec.submodule_search_locations:
        return
    folder = os.path.join(next(iter(spec.submodule_search_locations)), "linalg")
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = os.path.join(folder, "cython_blas" + suffix)
        if os.path.exists(path):
            break
    else:
        return
    try:
        import scipy  # noqa: F401  (the parent package, light: no submodules)

        ext = importlib.util.spec_from_file_location(name, path)
        if ext is None or ext.loader is None:
            return
        module = importlib.util.module_from_spec(ext)
        sys.modules[name] = module
        ext.loader.exec_module(module)
    except Exception:  # noqa: BLE001  (numba then runs its own, slower check)
        sys.modules.pop(name, None)
