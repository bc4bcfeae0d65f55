"""Sweep execution: one run (:func:`run_one`), the backends (local processes or a Dask
cluster) and :func:`execute`, the one code path that drives either backend, appends to the
run log, resumes, handles interruption and writes the outputs.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, TextIO

from planner.config.params import with_values
from planner.errors import HybridPlannerError
from planner.tuning.progress import ProgressReporter
from planner.tuning.report import write_outputs
from planner.tuning.runlog import RunLog, run_columns
from planner.tuning.spec import RUN_METRICS, Row, RunSpec, Sweep, SweepError
from planner.tuning.summary import summarize

if TYPE_CHECKING:
    from planner.sim.scenario import Scenario


#: The most local worker processes a sweep starts.
MAX_WORKERS = 256

# ============================================================================ one run

_SCENARIOS: dict[str, Scenario] = {}


def run_one(spec: RunSpec, scenario: Scenario | None = None) -> Row:
    """Run one spec and return its flat row (a pure function of the spec; only
    ``wall_time`` varies). The scenario is loaded from ``spec.scenario_path`` once per
    process unless given."""
    from planner.sim.metrics import RunMetrics

    t0 = time.perf_counter()
    if scenario is None:
        scenario = _SCENARIOS.get(spec.scenario_path)
        if scenario is None:
            from planner.sim.session import load_any

            scenario = _SCENARIOS[spec.scenario_path] = load_any(spec.scenario_path)
    message = ""
    try:
        params = with_values(scenario.params, dict(spec.overrides))
        sim = scenario.make_simulator(params=params, seed=spec.seed)
        m = sim.run()
        message = sim.message if m.status != "reached" else ""
    except (HybridPlannerError, ValueError, ArithmeticError) as exc:
        # A bad combination, not a broken installation: record it and go on with the sweep.
        m = RunMetrics(
            status="error",
            success=False,
            time_to_goal=None,
            sim_time=0.0,
            distance=0.0,
            path_length=None,
            path_ratio=None,
            min_clearance=math.inf,
            replans=0,
            stuck_events=0,
            collisions=0,
            oscillation=0.0,
            mean_abs_dw=0.0,
        )
        message = f"{type(exc).__name__}: {exc}"
    row: Row = {
        "key": spec.key,
        "combo": spec.combo,
        "scenario": spec.scenario,
        "seed": spec.seed,
    }
    row.update(dict(spec.values))
    metrics = m.to_dict()
    row.update({k: metrics[k] for k in ("status", "success", *RUN_METRICS)})
    row["message"] = " ".join(str(message).split())
    row["wall_time"] = time.perf_counter() - t0
    return row


# ============================================================================ executors


class _LocalBackend:
    """Local processes (spawn/forkserver); workers ignore SIGINT so Ctrl-C reaches only us,
    and die with this process (:func:`_worker_init`), so a SIGKILL leaves no worker, no
    forkserver and no resource tracker behind (those two exit when the workers are gone)."""

    def __init__(self, workers: int) -> None:
        import multiprocessing as mp

        method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        self.where = f"{workers} local process{'es' if workers != 1 else ''}"
        self.pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=mp.get_context(method),
            initializer=_worker_init,
            initargs=(os.getpid(),),
        )

    def submit(self, specs: Sequence[RunSpec], scenarios: Mapping[str, Any]) -> dict[Any, RunSpec]:
        return {self.pool.submit(run_one, s): s for s in specs}

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        return cf.as_completed(list(futures))

    def stop(self, futures: Iterable[Any]) -> list[Any]:
        """Cancel pending work; wait for running runs; return the futures that finished."""
        futs = list(futures)
        for f in futs:
            f.cancel()
        try:
            self.pool.shutdown(wait=True, cancel_futures=True)
        except KeyboardInterrupt:
            pass
        return [f for f in futs if f.done() and not f.cancelled() and f.exception() is None]

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


def _worker_init(parent_pid: int | None = None) -> None:
    """In each worker: ignore SIGINT (the sweep process handles it and stops the pool) and
    exit as soon as the sweep process ``parent_pid`` is gone. The workers' parent is the
    forkserver, which outlives a killed sweep as long as any worker runs, so a
    parent-death signal would not fire: a daemon thread watches the sweep process itself
    (a pidfd on Linux, else polling)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    from planner.kernels import prefer_jit

    prefer_jit()  # a worker runs many steps: numba's C dispatch beats the AOT type checks
    if parent_pid is not None:
        import threading

        threading.Thread(
            target=_watch_parent, args=(parent_pid,), name="sweep-parent-watch", daemon=True
        ).start()


def _process_gone(pid: int) -> bool:
    """True once ``pid`` has exited (a zombie counts as gone)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[-1].split()[0] in (b"Z", b"X")
    except (OSError, IndexError):
        return False


def _watch_parent(pid: int) -> None:
    import select

    fd: int | None = None
    try:
        fd = os.pidfd_open(pid)  # readable when the process exits (Linux >= 5.3)
    except ProcessLookupError:
        os._exit(1)
    except (AttributeError, OSError):
        fd = None
    while True:
        if fd is not None:
            ready, _, _ = select.select([fd], [], [], 1.0)
            if ready:
                os._exit(1)
        else:
            time.sleep(0.5)
            if _process_gone(pid):
                os._exit(1)


class _DaskBackend:
    """An existing Dask distributed cluster (``distributed.Client(address)``)."""

    def __init__(self, address: str) -> None:
        try:
            import distributed
        except ImportError:
            raise SweepError("--scheduler needs Dask: pip install 'dask[distributed]'") from None
        self._as_completed = distributed.as_completed
        host, port = scheduler_address(address)
        probe_scheduler(address, host, port, expect_greeting=address.strip().startswith("tcp"))
        try:
            self.client = distributed.Client(address, set_as_default=False, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"cannot connect to the Dask scheduler at {address}: {exc}") from None
        self.where = f"Dask scheduler {address}"
        self._shared: dict[str, Any] = {}

    @property
    def slots(self) -> int:
        """The cluster's worker threads (at least 1)."""
        try:
            return max(1, sum(self.client.nthreads().values()))
        except (OSError, TimeoutError, ValueError):
            return 1

    def submit(self, specs: Sequence[RunSpec], scenarios: Mapping[str, Any]) -> dict[Any, RunSpec]:
        for path, sc in scenarios.items():  # each scenario is sent to the workers once
            if path not in self._shared:
                self._shared[path] = self.client.scatter(sc, broadcast=True, hash=False)
        shared = self._shared
        return {
            self.client.submit(run_one, s, shared[s.scenario_path], pure=False): s for s in specs
        }

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        return iter(self._as_completed(list(futures), loop=self.client.loop))

    def stop(self, futures: Iterable[Any]) -> list[Any]:
        futs = list(futures)
        pending = [f for f in futs if not f.done()]
        if pending:
            self.client.cancel(pending)
        return [f for f in futs if f.status == "finished"]

    def close(self) -> None:
        self.client.close()


def scheduler_address(address: str) -> tuple[str, int]:
    """``(host, port)`` of a Dask scheduler address ``tcp://HOST:PORT`` (or ``tls://``, or
    a bare ``HOST:PORT``); raises :class:`SweepError` for anything else."""
    from urllib.parse import urlsplit

    text = str(address).strip()
    form = "expected tcp://HOST:PORT (or tls://HOST:PORT)"
    url = urlsplit(text if "://" in text else f"tcp://{text}")
    try:
        port = url.port
    except ValueError:
        port = None
    if url.scheme not in ("tcp", "tls") or not url.hostname or port is None or port == 0:
        raise SweepError(f"--scheduler {address!r}: {form}")
    if url.path not in ("", "/") or url.query or url.fragment:
        raise SweepError(f"--scheduler {address!r}: {form}")
    return url.hostname, port


def probe_scheduler(
    address: str, host: str, port: int, timeout: float = 3.0, *, expect_greeting: bool = True
) -> None:
    """One TCP connection to the scheduler, so that a wrong address fails in seconds (and
    before anything is created) instead of in Dask's own connect timeout. Over plain TCP a
    Dask scheduler sends its handshake as soon as it accepts (``expect_greeting``): a
    server that stays silent is not one (Dask's client would wait on it for minutes)."""
    import socket

    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            if expect_greeting:
                sock.settimeout(timeout)
                try:
                    greeting = sock.recv(1)
                except TimeoutError:
                    greeting = b""
                if not greeting:
                    raise SweepError(
                        f"{address} does not answer as a Dask scheduler (nothing received in "
                        f"{timeout:g} s)"
                    )
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise SweepError(f"cannot connect to the Dask scheduler at {address}: {reason}") from None


# ============================================================================ execute


def check_output_folder(out: Path) -> None:
    """Raise the ``OSError`` (naming ``out``) that creating or writing the output folder
    would raise: a file there, a parent that is a file, a read-only place."""
    from planner.fileio import check_writable

    check_writable(out, folder=True)
    for name in ("runs.csv", "summary.md", "plot.png", "best.yaml"):
        if (out / name).exists():
            check_writable(out / name)  # a folder in its place would fail after the runs


@dataclass(frozen=True)
class SweepResult:
    """What :func:`execute` did. ``rows`` are the sweep's finished runs in run order."""

    sweep: Sweep
    out_dir: Path
    rows: list[Row]
    summary: list[dict[str, Any]]
    total: int
    resumed: int
    executed: int
    dropped: int
    interrupted: bool
    wall_time: float
    files: dict[str, Path]

    @property
    def best(self) -> dict[str, Any] | None:
        return self.summary[0] if self.summary else None

    @property
    def runs_per_second(self) -> float:
        return self.executed / self.wall_time if self.wall_time > 0 else 0.0


def execute(
    sweep: Sweep,
    *,
    out_dir: str | os.PathLike[str],
    workers: int | None = None,
    scheduler: str | None = None,
    progress: TextIO | Literal["stderr"] | None = "stderr",
    on_row: Callable[[Row], None] | None = None,
) -> SweepResult:
    """Run the sweep's unfinished runs and write the outputs (see :mod:`planner.tuning.sweep`).

    Local processes by default (``workers``, default all cores), or the Dask cluster at
    ``scheduler`` (``tcp://host:port``). ``progress`` is a text stream (default: the
    current ``sys.stderr``) or None for silence. Rows are appended to runs.csv as runs finish;
    runs already there are skipped. On KeyboardInterrupt (or one raised by ``on_row``, which
    is called after each new row) pending runs are cancelled, the finished ones kept, the
    outputs written from them, and the result returned with ``interrupted=True``.
    """
    if workers is not None and workers < 1:
        raise SweepError(f"--workers must be at least 1, got {workers}")
    if workers is not None and workers > MAX_WORKERS:
        raise SweepError(f"--workers {workers} is more than {MAX_WORKERS} local processes")
    if scheduler is not None and not str(scheduler).strip():
        raise SweepError("--scheduler needs an address, e.g. tcp://HOST:8786")
    if workers is not None and scheduler:
        raise SweepError("--workers does not apply with --scheduler (the cluster has its own)")
    t_start = time.perf_counter()
    specs = sweep.runs()
    out = Path(out_dir)
    check_output_folder(out)
    dask = _DaskBackend(scheduler) if scheduler else None  # connect before creating anything
    try:
        out.mkdir(parents=True, exist_ok=True)
        log = RunLog(out / "runs.csv", run_columns(sweep))
    except BaseException:
        if dask is not None:
            dask.close()
        raise
    by_key = {s.key: s for s in specs}
    done: dict[str, Row] = {k: r for k, r in log.rows.items() if k in by_key}
    todo = [s for s in specs if s.key not in done]
    resumed = len(done)
    stream = sys.stderr if progress == "stderr" else progress
    reporter = ProgressReporter(len(specs), stream=stream, done=resumed, label=sweep.name)
    executed = 0
    interrupted = False
    try:
        if todo:
            backend: _LocalBackend | _DaskBackend
            if dask is not None:
                backend, dask = dask, None
            else:
                n = min(workers or os.cpu_count() or 1, len(todo))
                backend = _LocalBackend(n)
            reporter.message(
                f"sweep {sweep.name}: {len(specs)} runs ({len(sweep.combos)} combinations x "
                f"{len(sweep.scenarios)} scenarios x {sweep.repeats} repeats); "
                f"{resumed} already in runs.csv, {len(todo)} to run on {backend.where}"
                + (f"; dropped {log.dropped} partial line(s)" if log.dropped else "")
            )
            reporter.t0 = reporter.clock()
            futures: dict[Any, RunSpec] = {}
            consumed: set[Any] = set()
            try:
                used = {s.scenario_path for s in todo}
                scenarios = {
                    str(p): sweep.scenario(j)
                    for j, p in enumerate(sweep.scenarios)
                    if str(p) in used
                }
                futures = backend.submit(todo, scenarios)
                for fut in backend.as_completed(futures):
                    consumed.add(fut)
                    row = fut.result()
                    log.append(row)
                    done[row["key"]] = row
                    executed += 1
                    reporter.update()
                    if on_row is not None:
                        on_row(row)
            except KeyboardInterrupt:
                interrupted = True
                for fut in backend.stop(f for f in futures if f not in consumed):
                    row = fut.result()
                    log.append(row)
                    done[row["key"]] = row
                    executed += 1
                    reporter.update()
            except cf.process.BrokenProcessPool:
                raise SweepError(
                    "a worker process died; the finished runs are kept in runs.csv (run the "
                    "sweep again to resume). A script that runs sweeps must guard its code "
                    "with `if __name__ == '__main__':` (workers are spawned, not forked)"
                ) from None
            finally:
                backend.close()
        else:
            reporter.message(
                f"sweep {sweep.name}: all {len(specs)} runs already in {log.path}; "
                "writing the summary"
            )
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if dask is not None:
            dask.close()
        log.close()
        reporter.close()
    rows = [dict(done[s.key], combo=s.combo) for s in specs if s.key in done]
    summary = summarize(rows, sweep.rank_by, params=sweep.swept)
    notes = [
        f"{len(rows)} of {len(specs)} runs: {len(sweep.combos)} combinations x "
        f"{len(sweep.scenarios)} scenarios x {sweep.repeats} repeats; ranked by "
        f"{', '.join(sweep.rank_by)}.",
        "Scenarios: " + ", ".join(sweep.scenario(j).name for j in range(len(sweep.scenarios))),
    ]
    if interrupted:
        notes.append(f"Interrupted: {len(specs) - len(rows)} runs not done (re-run to resume).")
    files = {
        "runs.csv": log.path.resolve(),
        **write_outputs(sweep, rows, summary, out, notes=notes),
    }
    return SweepResult(
        sweep=sweep,
        out_dir=out,
        rows=rows,
        summary=summary,
        total=len(specs),
        resumed=resumed,
        executed=executed,
        dropped=log.dropped,
        interrupted=interrupted,
        wall_time=time.perf_counter() - t_start,
        files=files,
    )
