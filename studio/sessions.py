"""Sessions in the studio: export the session as one zip (map YAML + image + scenario +
parameters, :mod:`planner.sim.session`), open one (upload of that zip), and what happens to
the tuned parameters when the user switches to another map / scenario.

Switching keeps the tuned robot parameters (``astar_global``, ``inflation_layer``,
``apf_local``) by default and takes the new scenario's simulation settings (seed, time
limit, laser); "use the scenario's own parameters" switches with the scenario's parameters
as its file gives them. "Use this scenario's parameters" puts the current scenario's own
parameters back at any time. An opened session brings its own parameters.
"""

from __future__ import annotations

import shutil
import tempfile
from concurrent.futures import CancelledError, Future
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.config.params import Params, overrides_from_nested, to_nested, with_values
from planner.errors import HybridPlannerError, ParameterError
from planner.sim.scenario import Scenario
from planner.sim.session import SCENARIO_MEMBER, read_session, read_zip_members, session_bytes
from studio import files as F
from studio.session_panel import KEEP_TUNED, SWITCH_CHOICES
from studio.targets import Entry

if TYPE_CHECKING:
    from studio.core import StudioCore
    from studio.param_history import ParamHistory


def is_session_zip(content: bytes, *, max_bytes: int) -> bool:
    """Whether an uploaded zip is a session (it has a ``scenario.yaml``), not a map zip.
    A zip that cannot be read is not a session (the map upload reports why)."""
    try:
        return SCENARIO_MEMBER in read_zip_members(content, source="upload", max_bytes=max_bytes)
    except HybridPlannerError:
        return False


def keep_tuned(scenario_params: Params, tuned: Params) -> Params:
    """``scenario_params`` with the robot parameters of ``tuned`` (the simulation settings
    stay the scenario's). Raises ParameterError if the mix breaks a cross-field rule."""
    robot = overrides_from_nested(to_nested(tuned, simulation=False), source="")
    return with_values(scenario_params, robot)


class Sessions:
    """Session export / open and the parameter choice on a switch, for one studio."""

    def __init__(self, core: StudioCore) -> None:
        self.core = core
        self.keep_params = True
        #: the undo history (wired by the studio); None: changes are not undoable
        self.history: ParamHistory | None = None
        #: the current scenario's own parameters (as its file gives them)
        self.own_params: Params = core.scenario.params

    # ------------------------------------------------------------------ switching

    def params_for(self, sc: Scenario, client: Any = None) -> Scenario:
        """``sc`` as the switch should load it: with the tuned parameters kept (the default)
        or with its own. Remembers ``sc``'s own parameters."""
        self.own_params = sc.params
        if not self.keep_params or self.core.runner is None:
            return sc
        try:
            return sc.with_changes(params=keep_tuned(sc.params, self.core.current_params()))
        except ParameterError as exc:
            self.core.notify(
                client,
                "Scenario's parameters used",
                f"the tuned parameters do not fit {sc.name} ({exc})",
                error=True,
            )
            return sc

    def set_keep_params(self, choice: str) -> bool:
        if choice not in SWITCH_CHOICES:
            return False
        self.keep_params = choice == KEEP_TUNED
        return True

    def use_scenario_params(self, client: Any = None) -> Future[Any]:
        """Put the current scenario's own parameters back."""
        h = self.history  # one undoable step when wired (studio.param_history)
        fut = (
            self.core.sim().set_params(self.own_params)
            if h is None
            else h.set_params(self.own_params, client)
        )
        if fut is None:
            done_now: Future[Any] = Future()
            done_now.set_exception(ParameterError("the scenario's parameters were refused"))
            return done_now

        def done(f: Future[Any]) -> None:
            if f.cancelled():
                return
            if f.exception() is not None:
                self.core.notify(client, "Parameters not reset", str(f.exception()), error=True)
            else:
                self.core.notify(
                    client, "Scenario's parameters", f"{self.core.scenario.name}'s own parameters"
                )

        fut.add_done_callback(done)
        return fut

    # ------------------------------------------------------------------ export / open

    def export_session(self, client: Any = None) -> tuple[str, bytes] | None:
        """Download the session zip (and save it in the export folder, if any)."""
        core = self.core
        try:
            sc = core.current_scenario()
        except (CancelledError, TimeoutError) as exc:
            core.notify(client, "Session not exported", f"simulator busy ({exc!r})", error=True)
            return None
        try:
            data = session_bytes(sc)
        except HybridPlannerError as exc:
            core.notify(client, "Session not exported", str(exc), error=True)
            return None
        name = F.sanitize_filename(f"{sc.name}_session.zip")
        core.deliver(client, name, data)
        return name, data

    def open_session(self, name: str, content: bytes) -> tuple[Scenario, Entry]:
        """Read an uploaded session zip (raises HybridPlannerError naming the upload) and
        keep a copy in the studio's temp folder, so the dropdown can load it again."""
        fname = F.base_name(name)
        sc = read_session(content, source=fname, max_bytes=self.core.max_upload_bytes)
        folder = Path(tempfile.mkdtemp(prefix="session-", dir=self.core.temp_dir()))
        try:
            path = folder / F.sanitize_filename(fname, default="session.zip")
            F.save_export(folder, path.name, bytes(content))
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        self.own_params = sc.params
        sc = sc.with_changes(path=path)
        return sc, Entry(f"session: {path.stem}", path, "session")
