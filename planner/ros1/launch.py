"""Start the ROS 1 stack (roscore if needed, then roslaunch): what ``hybrid-planner ros
launch`` runs (its options are :mod:`planner.cli.ros`).

Runs from any interpreter (it needs no rospy itself): it talks to the master over XML-RPC,
starts Debian's ``roscore``, ``roslaunch`` and optionally ``rosbag record`` as child
processes, and stops every one of them on exit, Ctrl-C or SIGTERM (SIGINT first so roslaunch
shuts its nodes down, then SIGTERM and SIGKILL to every process left in the tree).

The nodes run with the ROS interpreter (:func:`ros_python`): ``$HYBRID_PLANNER_ROS_PYTHON``,
else the repository's ``.venv-ros/bin/python`` made by ``scripts/setup_ros.sh``.

Usage (shell)::

    hybrid-planner ros launch house --params studio_export.yaml
    hybrid-planner ros launch maps/scenarios/wall_goal.yaml --free-port --record run.bag
    python -m planner.cli.ros launch house        # the same without the console script

    run_launch("house", params="studio_export.yaml")  # from Python
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import xmlrpc.client
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

from planner.errors import HybridPlannerError

REPO_ROOT = Path(__file__).resolve().parents[2]
ROS_DIR = REPO_ROOT / "ros"
PACKAGE_DIR = ROS_DIR / "hybrid_planner_ros"
LAUNCH_FILE = PACKAGE_DIR / "launch" / "hybrid_planner.launch"
SCENARIO_DIR = REPO_ROOT / "maps" / "scenarios"
DEFAULT_SCENARIO = SCENARIO_DIR / "house.yaml"
DEFAULT_MASTER_URI = "http://localhost:11311"
RVIZ_CONFIG = PACKAGE_DIR / "rviz" / "nav.rviz"

#: Topics ``--record`` writes (what ``hybrid-planner bag analyze`` and the seed's analysis
#: read, plus the stack's own status topics; ``/map`` is latched, so the bag has it).
RECORD_TOPICS = (
    "/map",
    "/odom",
    "/scan",
    "/global_path",
    "/goal",
    "/move_base_simple/goal",
    "/cmd_vel",
    "/tf",
    "/tf_static",
    "/replan",
    "/sim/status",
    "/apf/status",
)


class RosLaunchError(HybridPlannerError):
    """ROS is missing, a master cannot be reached or started, or a process failed."""


# --------------------------------------------------------------------------------------------
# Interpreter, master and processes
# --------------------------------------------------------------------------------------------


def ros_python() -> Path | None:
    """The interpreter that imports both rospy and this project, or None."""
    env = os.environ.get("HYBRID_PLANNER_ROS_PYTHON")
    if env:
        return Path(env)
    venv = REPO_ROOT / ".venv-ros" / "bin" / "python"
    return venv if os.access(venv, os.X_OK) else None


def ros_tool(name: str) -> str | None:
    """Path of a ROS command-line tool (``roscore``, ``roslaunch``, ``rosbag``)."""
    found = shutil.which(name)
    if found:
        return found
    alt = Path("/usr/bin") / name
    return str(alt) if os.access(alt, os.X_OK) else None


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        port: int = s.getsockname()[1]
        return port


def master_uri_port(uri: str) -> tuple[str, int]:
    """(host, port) of a ROS_MASTER_URI."""
    u = urlparse(uri)
    if u.scheme != "http" or not u.hostname:
        raise RosLaunchError(f"ROS_MASTER_URI {uri!r} is not an http://host:port URI")
    return u.hostname, u.port or 11311


def master_alive(uri: str, timeout: float = 1.0) -> bool:
    """True if a ROS master answers ``getPid`` at ``uri``."""

    class _Transport(xmlrpc.client.Transport):
        def make_connection(self, host: Any) -> Any:
            conn = super().make_connection(host)
            conn.timeout = timeout
            return conn

    try:
        with xmlrpc.client.ServerProxy(uri, transport=_Transport()) as proxy:
            reply: Any = proxy.getPid("/hybrid_planner_launch")
        code = reply[0]
    except (OSError, xmlrpc.client.Error, ValueError):
        return False
    return bool(code == 1)


def wait_for_master(uri: str, timeout: float, proc: subprocess.Popen[Any] | None = None) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if master_alive(uri):
            return
        if proc is not None and proc.poll() is not None:
            raise RosLaunchError(f"roscore exited with status {proc.returncode}")
        time.sleep(0.1)
    raise RosLaunchError(f"no ROS master at {uri} after {timeout:g} s")


def process_tree(pid: int) -> list[int]:
    """``pid`` and all its descendants (from /proc; nodes in their own sessions included)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="utf-8", errors="replace") as f:
                stat = f.read()
        except OSError:
            continue
        # pid (comm) state ppid ...: comm may hold spaces and parentheses
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    out: list[int] = []
    todo = [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(children.get(p, ()))
    return out


def _signal_all(pids: Sequence[int], sig: int) -> None:
    for p in pids:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(p, sig)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8", errors="replace") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def stop_process(
    proc: subprocess.Popen[Any], *, first: int = signal.SIGINT, grace: float = 10.0
) -> int | None:
    """Stop ``proc`` and everything it started: ``first`` (SIGINT lets roslaunch and rosbag
    shut down cleanly), after ``grace`` s SIGTERM to the whole tree, after 2 s more SIGKILL.
    Returns the exit status."""
    if proc.poll() is not None:
        leftovers = [p for p in process_tree(proc.pid)[1:] if _alive(p)]
        _signal_all(leftovers, signal.SIGKILL)
        return proc.returncode
    tree = process_tree(proc.pid)
    with contextlib.suppress(ProcessLookupError):
        proc.send_signal(first)
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        pass
    tree = sorted(set(tree) | set(process_tree(proc.pid)))
    rest = [p for p in tree if _alive(p)]
    if rest:
        _signal_all(rest, signal.SIGTERM)
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and any(_alive(p) for p in rest):
            time.sleep(0.05)
        _signal_all([p for p in rest if _alive(p)], signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=2.0)
    return proc.returncode


def ros_env(master_uri: str, *, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of the ROS processes: the master, ``ros/`` on ROS_PACKAGE_PATH, the
    nodes' interpreter."""
    env = dict(os.environ if base is None else base)
    env.pop("PYTHONHOME", None)
    env["ROS_MASTER_URI"] = master_uri
    paths = [p for p in env.get("ROS_PACKAGE_PATH", "").split(":") if p]
    if str(ROS_DIR) not in paths:
        paths.insert(0, str(ROS_DIR))
    env["ROS_PACKAGE_PATH"] = ":".join(paths)
    py = ros_python()
    if py is not None:
        env["HYBRID_PLANNER_ROS_PYTHON"] = str(py)
    host = urlparse(master_uri).hostname or ""
    if host in ("127.0.0.1", "localhost") and not (env.get("ROS_IP") or env.get("ROS_HOSTNAME")):
        env["ROS_IP"] = "127.0.0.1"  # a loopback master: keep the whole graph on loopback
    return env


@contextlib.contextmanager
def roscore(
    master_uri: str | None = None, *, port: int | None = None, timeout: float = 20.0
) -> Iterator[tuple[str, subprocess.Popen[Any] | None]]:
    """Use the master at ``master_uri`` (default ``$ROS_MASTER_URI``) if one answers, else
    start ``roscore`` on its port (or on ``port``; 0 = a free port) and stop it on exit.
    Yields ``(uri, process or None)``."""
    proc: subprocess.Popen[Any] | None = None
    if port is not None:
        uri = f"http://127.0.0.1:{port or free_port()}"
        if port and master_alive(uri):
            yield uri, None
            return
    else:
        uri = master_uri or os.environ.get("ROS_MASTER_URI") or DEFAULT_MASTER_URI
        if master_alive(uri):
            yield uri, None
            return
    host, p = master_uri_port(uri)
    if host not in ("localhost", "127.0.0.1", socket.gethostname(), socket.getfqdn()):
        raise RosLaunchError(f"no ROS master answers at {uri}, and it is not this machine")
    exe = ros_tool("roscore")
    if exe is None:
        raise RosLaunchError("roscore not found: run scripts/setup_ros.sh")
    proc = subprocess.Popen(
        [exe, "-p", str(p)],
        env=ros_env(uri),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        wait_for_master(uri, timeout, proc)
        yield uri, proc
    finally:
        stop_process(proc, grace=5.0)


# --------------------------------------------------------------------------------------------
# The launch
# --------------------------------------------------------------------------------------------


def resolve_scenario(name: str | None) -> Path:
    """A scenario path, or a bundled scenario's name (``house``, ``wall_goal``, ...)."""
    if not name:
        return DEFAULT_SCENARIO
    p = Path(name)
    if p.exists():
        return p.resolve()
    for cand in (SCENARIO_DIR / name, SCENARIO_DIR / f"{name}.yaml"):
        if cand.exists():
            return cand.resolve()
    known = ", ".join(sorted(q.stem for q in SCENARIO_DIR.glob("*.yaml")))
    raise RosLaunchError(f"{name}: no such scenario file (bundled scenarios: {known})")


def write_params_file(
    scenario: Path, params_file: str | None, sets: Mapping[str, str], folder: Path
) -> Path:
    """The parameter YAML roslaunch loads: ``params_file`` (validated) or the scenario's own
    parameters, with ``--set`` overrides; written in the ROS 1 layout with the simulation block
    (the scenario's seed, time limit and laser unless the file sets them) for sim_robot."""
    from planner.config.params import from_yaml, to_yaml, with_values
    from planner.fileio import read_bytes_limited
    from planner.sim.scenario import load_scenario

    sc = load_scenario(scenario)
    if params_file:
        try:
            data = read_bytes_limited(params_file, what="parameter file")
            text = data.decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise RosLaunchError(f"{params_file}: cannot read the parameters: {exc}") from None
        params = from_yaml(text, source=params_file, base=sc.params)  # a robot file: no seed
    else:
        params = sc.params
    if sets:
        params = with_values(params, dict(sets))
    out = folder / "params.yaml"
    out.write_text(
        to_yaml(
            params,
            layout="ros1",
            header=f"hybrid-planner ros launch: {scenario.name}",
            simulation=True,
        ),
        encoding="utf-8",
    )
    return out


def launch_command(
    params_yaml: Path,
    scenario: Path,
    *,
    python: Path | None,
    publish_goal: bool = True,
    real_time_factor: float = 1.0,
    sim: bool = True,
    rviz: bool = False,
    extra: Sequence[str] = (),
) -> list[str]:
    exe = ros_tool("roslaunch")
    if exe is None:
        raise RosLaunchError("roslaunch not found: run scripts/setup_ros.sh")
    args = [
        exe,
        str(LAUNCH_FILE),
        f"params:={params_yaml}",
        f"scenario:={scenario}",
        f"publish_goal:={'true' if publish_goal else 'false'}",
        f"real_time_factor:={real_time_factor:g}",
        f"sim:={'true' if sim else 'false'}",
    ]
    if rviz:
        args.append("rviz:=true")
    if python is not None:
        args.append(f"python:={python}")
    return args + list(extra)


def rviz_problem(env: Mapping[str, str] | None = None) -> str | None:
    """Why ``--rviz`` cannot start RViz (not installed, no display), or None."""
    if ros_tool("rviz") is None:
        return "rviz is not installed: run scripts/setup_ros.sh --rviz (apt-get install rviz)"
    if not (os.environ if env is None else env).get("DISPLAY"):
        return "--rviz needs an X display and DISPLAY is not set"
    return None


def parse_sets(items: Sequence[str] | None) -> dict[str, str]:
    """``["section.key=value", ...]`` -> ``{section.key: value}``."""
    out: dict[str, str] = {}
    for item in items or ():
        if "=" not in item:
            raise RosLaunchError(f"--set expects section.key=value, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def run_launch(
    scenario: str | None = None,
    *,
    params: str | None = None,
    sets: Sequence[str] | None = None,
    port: int | None = None,
    publish_goal: bool = True,
    sim: bool = True,
    real_time_factor: float = 1.0,
    record: str | None = None,
    duration: float | None = None,
    python: str | os.PathLike[str] | None = None,
    rviz: bool = False,
) -> int:
    """Launch the stack on ``scenario`` (a path or a bundled name; None: the house) and wait
    until roslaunch ends, ``duration`` wall seconds pass, Ctrl-C or SIGTERM; then stop every
    process started. Returns roslaunch's exit status (0 after a requested stop).

    Args:
        params: parameter YAML (ROS 1 or ROS 2 layout; None: the scenario's parameters).
        sets: ``section.key=value`` overrides on top.
        port: None uses the master at ``$ROS_MASTER_URI`` (or starts one on its port); a
            number starts a roscore on that port (0: a free port) unless one answers there.
        publish_goal: send the scenario's goal at start.
        sim: also run the simulated robot (False: a real robot provides the sensors and TF).
        real_time_factor: simulated seconds per wall second.
        record: also ``rosbag record`` :data:`RECORD_TOPICS` into this file.
        python: the nodes' interpreter (default :func:`ros_python`).
        rviz: also start RViz with ``ros/hybrid_planner_ros/rviz/nav.rviz`` on ``$DISPLAY``.

    Raises:
        RosLaunchError: no ROS interpreter or tool (rviz too with ``rviz``, or no
            ``DISPLAY``), an unknown scenario, a bad
            ``real_time_factor`` or ``sets`` item, a master that cannot be reached or started.
    """
    exe = Path(python) if python else ros_python()
    if exe is None:
        raise RosLaunchError(
            "no ROS interpreter: run scripts/setup_ros.sh (makes .venv-ros) or set "
            "HYBRID_PLANNER_ROS_PYTHON"
        )
    scenario_path = resolve_scenario(scenario)
    if rviz:
        problem = rviz_problem()
        if problem:
            raise RosLaunchError(problem)
    if not (real_time_factor > 0 and real_time_factor < float("inf")):
        raise RosLaunchError(f"--real-time-factor must be positive, got {real_time_factor}")
    stop = {"flag": False}

    def on_term(_sig: int, _frame: Any) -> None:
        stop["flag"] = True

    old = signal.signal(signal.SIGTERM, on_term)
    try:
        with tempfile.TemporaryDirectory(prefix="hybrid-planner-ros-") as tmp:
            params_yaml = write_params_file(scenario_path, params, parse_sets(sets), Path(tmp))
            with roscore(port=port) as (uri, core):
                env = ros_env(uri)
                if python:
                    env["HYBRID_PLANNER_ROS_PYTHON"] = str(exe)
                print(
                    f"ROS master {uri} ({'started' if core else 'running'}); "
                    f"scenario {scenario_path}",
                    flush=True,
                )
                print(f"  export ROS_MASTER_URI={uri}", flush=True)
                recorder = None
                if record:
                    recorder = start_recorder(record, env)
                launch = subprocess.Popen(
                    launch_command(
                        params_yaml,
                        scenario_path,
                        python=exe,
                        publish_goal=publish_goal,
                        real_time_factor=real_time_factor,
                        sim=sim,
                        rviz=rviz,
                    ),
                    env=env,
                    stdin=subprocess.DEVNULL,
                    start_new_session=True,
                )
                t_end = time.monotonic() + duration if duration else None
                status: int | None = None
                try:
                    while status is None and not stop["flag"]:
                        if t_end is not None and time.monotonic() >= t_end:
                            break
                        try:
                            status = launch.wait(timeout=0.2)
                        except subprocess.TimeoutExpired:
                            pass
                except KeyboardInterrupt:
                    pass
                finally:
                    code = stop_process(launch, grace=15.0)
                    if recorder is not None:
                        stop_process(recorder, grace=10.0)
                        print(f"recorded {record}", flush=True)
                return 0 if status is None else int(code or 0)
    finally:
        signal.signal(signal.SIGTERM, old)


def start_recorder(path: str, env: Mapping[str, str]) -> subprocess.Popen[Any]:
    """``rosbag record -O path`` of :data:`RECORD_TOPICS` (stop it with SIGINT)."""
    exe = ros_tool("rosbag")
    if exe is None:
        raise RosLaunchError("rosbag not found: run scripts/setup_ros.sh")
    out = Path(path).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen(
        [exe, "record", "-O", str(out), *RECORD_TOPICS],
        env=dict(env),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        start_new_session=True,
    )
