"""The Files tab's actions: upload a map (a zip, or its YAML then its image), import parameter
YAML, export the parameters (ROS 1 / ROS 2 YAML) and the scenario. Uploads are size-capped and
validated (:mod:`studio.files`); a bad file notifies the client and changes nothing. Exports
are downloaded and, with an export folder, saved there.
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
from concurrent.futures import CancelledError, Future
from pathlib import Path
from typing import Any

import yaml

from planner.config.params import from_yaml, to_yaml
from planner.errors import HybridPlannerError
from planner.sim.scenario import Scenario, scenario_on_map
from planner.world.maps.semantics import DEFAULT_SEMANTICS
from studio import files as F
from studio.core import StudioCore
from studio.param_history import ParamHistory
from studio.scenarios import Scenarios
from studio.sessions import Sessions, is_session_zip
from studio.targets import Entry


class FileActions:
    """Uploads, imports and exports of one studio. A map YAML uploaded alone waits (per
    client) in ``pending_uploads`` for its image."""

    def __init__(self, core: StudioCore, scenarios: Scenarios) -> None:
        self.core = core
        self.scenarios = scenarios
        self.pending_uploads: dict[Any, tuple[str, bytes]] = {}
        #: session zips (:mod:`studio.sessions`), once wired
        self.sessions: Sessions | None = None
        #: the undo history: an import is one undoable step (once wired)
        self.history: ParamHistory | None = None

    def forget_client(self, client_id: Any) -> None:
        self.pending_uploads.pop(client_id, None)

    def upload_map(
        self, name: str, content: bytes, client: Any = None, *, map_semantics: str | None = None
    ) -> bool:
        """Handle one uploaded file: a zip (YAML + image), a YAML (kept until its image
        arrives) or an image (paired with the YAML uploaded before). A bad upload notifies
        the client and leaves the current map untouched. ``map_semantics`` is the map
        loader's (ros1 | nav2-humble | nav2-jazzy; None: the default, nav2-jazzy)."""
        core = self.core
        fname = F.base_name(name)
        key = getattr(client, "client_id", None)
        try:
            F.check_size(fname, content, core.max_upload_bytes)
            kind = F.kind_of(fname)
            if (
                kind == "zip"
                and self.sessions is not None
                and is_session_zip(content, max_bytes=core.max_upload_bytes)
            ):
                return self._open_session(fname, content, client)
            if kind == "zip":
                upload = F.split_zip(fname, content, core.max_upload_bytes)
            elif kind == "yaml":
                doc = F.check_map_yaml_upload(fname, content)  # refuse a bad YAML at once
                self.pending_uploads[key] = (fname, bytes(content))
                want = doc.get("image") if isinstance(doc.get("image"), str) else None
                core.notify(
                    client,
                    "Map YAML received",
                    f"now upload its image{f' ({F.base_name(want)})' if want else ''}",
                )
                return False
            elif kind == "image":
                pending = self.pending_uploads.pop(key, None)
                if pending is None:
                    raise F.UploadError(
                        f"{fname}: upload the map YAML first (or one .zip with YAML and image)"
                    )
                upload = F.MapUpload(pending[0], pending[1], fname, bytes(content))
            else:
                raise F.UploadError(
                    f"{fname}: expected a map .zip, a map .yaml or its .pgm/.png/.bmp image"
                )
            loaded = F.load_upload(upload, semantics=map_semantics or DEFAULT_SEMANTICS)
            # the start and goal first, so that a map without room fails naming the upload
            yaml_name, img_name = F.saved_names(upload)
            sc = scenario_on_map(
                loaded,
                Path(yaml_name),
                params=core.current_params(),
                name=f"{F.base_name(upload.yaml_name)} + {F.base_name(upload.image_name)}",
            )
            ypath = self._save_upload(upload)
        except HybridPlannerError as exc:
            core.notify(client, "Map not loaded", str(exc), error=True)
            return False
        except OSError as exc:  # the server's disk: no server path in the message
            core.notify(
                client,
                "Map not loaded",
                f"{fname}: cannot save the upload ({exc.strerror})",
                error=True,
            )
            return False
        saved = dataclasses.replace(
            loaded,
            yaml_path=ypath,
            image_path=ypath.parent / img_name,
            meta={**loaded.meta, "image": img_name},
        )
        sc = sc.with_changes(map_path=ypath, map=saved)
        entry = Entry(f"upload: {ypath.stem}", ypath, "upload")
        self.scenarios.add_upload(entry)
        ok = self.scenarios.switch(sc, entry, client)
        if ok and loaded.warnings:
            core.notify(client, "Map warnings", "; ".join(w.message for w in loaded.warnings))
        return ok

    def _open_session(self, fname: str, content: bytes, client: Any) -> bool:
        """An uploaded session zip: its map, scenario and parameters replace the current."""
        assert self.sessions is not None
        try:
            sc, entry = self.sessions.open_session(fname, content)
        except HybridPlannerError as exc:
            self.core.notify(client, "Session not opened", str(exc), error=True)
            return False
        except OSError as exc:
            self.core.notify(
                client,
                "Session not opened",
                f"{fname}: cannot save it ({exc.strerror})",
                error=True,
            )
            return False
        self.scenarios.add_upload(entry)
        return self.scenarios.switch(sc, entry, client)

    def _save_upload(self, upload: F.MapUpload) -> Path:
        """Write a validated upload into a new folder of the studio's temp folder; on any
        failure the folder is removed again (nothing half-written stays)."""
        folder = Path(tempfile.mkdtemp(prefix="upload-", dir=self.core.temp_dir()))
        try:
            return F.write_uploaded_map(folder, upload)
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise

    def import_params(self, name: str, content: bytes, client: Any = None) -> Future[Any] | None:
        """Restore parameters from an uploaded ROS 1 / ROS 2 YAML (over the current values)."""
        core = self.core
        try:
            F.check_size(name, content, min(core.max_upload_bytes, F.MAX_PARAMS_BYTES))
            new = from_yaml(content, base=core.current_params(), source=F.base_name(name))
        except HybridPlannerError as exc:
            core.notify(client, "Parameters not imported", str(exc), error=True)
            return None
        # one undoable step when the history is wired (studio.param_history)
        fut = (
            core.sim().set_params(new)
            if self.history is None
            else self.history.set_params(new, client)
        )
        if fut is None:  # refused (the history's validation notified the client)
            return None

        def done(f: Future[Any]) -> None:
            if f.cancelled():
                return
            if f.exception() is not None:
                core.notify(client, "Parameters not imported", str(f.exception()), error=True)
            else:
                core.notify(client, "Parameters imported", F.base_name(name))

        fut.add_done_callback(done)
        return fut

    def export_params(self, layout: str = "ros1", client: Any = None) -> tuple[str, bytes]:
        if layout not in ("ros1", "ros2"):
            raise ValueError(f"layout must be 'ros1' or 'ros2', got {layout!r}")
        core = self.core
        text = to_yaml(core.current_params(), layout=layout)  # type: ignore[arg-type]
        name = F.sanitize_filename(f"{core.scenario.name}_params_{layout}.yaml")
        data = text.encode("utf-8")
        core.deliver(client, name, data)
        return name, data

    def export_scenario(self, client: Any = None) -> tuple[str, bytes] | None:
        core = self.core
        try:
            sc = core.current_scenario()
        except (CancelledError, TimeoutError) as exc:
            core.notify(client, "Scenario not exported", f"simulator busy ({exc!r})", error=True)
            return None
        if core.entry.kind == "session" or sc.map.yaml_path is None:
            # the map lives in memory (an opened session): only the session zip holds it
            core.notify(
                client,
                "Scenario YAML without its map",
                "this map came in a session zip: Export > Session (zip) keeps the map, "
                "scenario and parameters together",
            )
        uploaded = core.entry.kind in ("upload", "session")
        if core.export_dir is not None and uploaded and sc.map.yaml_path is not None:
            # keep the uploaded map next to the exported scenario
            for src in (sc.map_path, *_map_images(sc)):
                try:
                    F.save_export(core.export_dir, src.name, src.read_bytes())
                except (OSError, F.UploadError) as exc:
                    core.notify(client, "Map not saved", str(exc), error=True)
            doc = sc.to_dict(relative_to=core.export_dir)
            doc["map"] = F.sanitize_filename(sc.map_path.name)
        elif core.export_dir is not None:
            doc = sc.to_dict(relative_to=core.export_dir)
        else:
            doc = sc.to_dict()
            doc["map"] = sc.map_path.name if uploaded else str(sc.map_path)
        text = yaml.safe_dump(doc, sort_keys=False)
        name = F.sanitize_filename(f"{sc.name}_scenario.yaml")
        data = text.encode("utf-8")
        core.deliver(client, name, data)
        return name, data


def _map_images(sc: Scenario) -> list[Path]:
    img = sc.map.meta.get("image") if isinstance(sc.map.meta, dict) else None
    if isinstance(img, str):
        p = sc.map_path.parent / img
        if p.is_file():
            return [p]
    return []
