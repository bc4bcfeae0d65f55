"""The tools without a browser: the client script's channel, shortcuts, number-box answers,
map information, undo / redo / reset to defaults."""

from __future__ import annotations

import base64
import json
import zlib
from collections.abc import Iterator

import numpy as np
import pytest

from planner.config.params import Params
from studio.app import Studio
from studio.client_js import data_html, loader_html, map_info
from studio.param_history import ALL, defaults_for, groups
from studio.session_panel import KEEP_TUNED, USE_SCENARIO
from studio.view_tools import nice_grid_step


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(port=0)
    st.start()
    st.pause().result(5)
    yield st
    st.stop()


def _send(studio: Studio, cmd: str, **kw: object) -> bool:
    return studio.tools.bridge.dispatch(None, json.dumps({"cmd": cmd, "seq": 1, **kw}))


def test_map_info_round_trips_the_costmap() -> None:
    cost = np.arange(12, dtype=np.uint8).reshape(3, 4)
    from planner.world.grid import GridGeometry

    g = GridGeometry(4, 3, 0.05, -1.0, 2.0)
    info = map_info(g, cost, key=(1, 2))
    back = np.frombuffer(zlib.decompress(base64.b64decode(info["cost"])), np.uint8)
    assert np.array_equal(back.reshape(3, 4), cost)
    assert info["origin"] == [-1.0, 2.0] and info["width"] == 4 and info["height"] == 3
    assert map_info(g, np.zeros((2, 2), np.uint8))["cost"] is None  # wrong shape: not sent


def test_html_escapes_and_loader() -> None:
    h = data_html("x", "cfg", {"a": "\"'<>"})
    assert "<>" not in h.split("data-cfg=")[1].split(" style")[0]
    assert 'onerror="' in loader_html("console.log('hi')")


def test_grid_step_is_1_2_5() -> None:
    assert nice_grid_step(15.0) == 1.0
    assert nice_grid_step(100.0) == 10.0
    assert nice_grid_step(40.0) == 5.0


def test_bad_messages_are_ignored(studio: Studio) -> None:
    b = studio.tools.bridge
    for text in ("", "not json", "[]", '{"cmd": 3}', '{"cmd": "nope"}', "x" * 300_000):
        assert not b.dispatch(None, text)
    _send(studio, "key")  # no key: nothing happens
    assert studio.runner.paused


def test_space_toggles_play_and_pause(studio: Studio, wait) -> None:
    assert _send(studio, "key", key="space")
    wait(lambda: not studio.runner.paused)
    _send(studio, "key", key="space")
    wait(lambda: studio.runner.paused)
    t = studio.runner.latest().t
    _send(studio, "key", key="s")
    wait(lambda: studio.runner.latest().t > t)
    _send(studio, "key", key="r")
    wait(lambda: studio.runner.latest().t == 0.0)


def test_invalid_number_names_the_parameter_and_the_value_in_force(studio: Studio) -> None:
    ctl = studio.panels.params["apf_local.att_gain"]
    uuid = ctl.handle._impl.uuid
    v = studio.current_params().local_planner.att_gain
    assert _send(studio, "invalid_number", ids=["mantine-x", uuid], text="abc")
    msg = studio.messages[-1]
    assert "apf_local.att_gain" in msg and "'abc' is not a number" in msg and f"{v:g}" in msg
    assert studio.current_params().local_planner.att_gain == v


def test_undo_redo_and_reset(studio: Studio, wait) -> None:
    h = studio.history
    p0 = studio.current_params().local_planner.att_gain
    studio.set_param("apf_local.att_gain", p0 + 0.5).result(5)
    studio.set_param("apf_local.rep_gain", 3.0).result(5)
    h.undo().result(5)
    assert studio.current_params().local_planner.rep_gain != 3.0
    h.undo().result(5)
    assert studio.current_params().local_planner.att_gain == p0
    h.redo().result(5)
    assert studio.current_params().local_planner.att_gain == p0 + 0.5
    h.undo().result(5)
    # refused changes are not recorded
    n = len(h.undo_stack)
    assert studio.set_param("apf_local.att_gain", -5.0) is None
    assert len(h.undo_stack) == n
    # reset one group to the tree's defaults; undo brings the scenario's values back
    studio.set_param("apf_local.rep_gain", 3.0).result(5)
    h.reset("apf_local").result(5)
    d = Params()
    assert studio.current_params().local_planner.rep_gain == d.local_planner.rep_gain
    h.undo().result(5)
    assert studio.current_params().local_planner.rep_gain == 3.0
    assert groups()[0] == ALL and "apf_local" in groups()
    assert set(defaults_for("apf_local")) < set(defaults_for(ALL))
    assert h.reset("no such group") is None


def test_yaml_import_scenario_params_and_switches_are_undoable(studio: Studio, wait) -> None:
    """A parameter YAML import, *Use this scenario's parameters* and a scenario switch (an
    opened session goes the same way) are each one undo step; redo applies them again."""
    h = studio.history
    att0 = studio.current_params().local_planner.att_gain
    n = len(h.undo_stack)
    fut = studio.import_params("tuned.yaml", f"apf_local: {{att_gain: {att0 + 1.25}}}\n".encode())
    assert fut is not None
    fut.result(5)
    assert studio.current_params().local_planner.att_gain == att0 + 1.25
    assert len(h.undo_stack) == n + 1
    h.undo().result(5)
    assert studio.current_params().local_planner.att_gain == att0
    h.redo().result(5)
    assert studio.current_params().local_planner.att_gain == att0 + 1.25
    # the scenario's own parameters back: one step, undone
    studio.use_scenario_params().result(5)
    assert studio.current_params().local_planner.att_gain == att0
    h.undo().result(5)
    assert studio.current_params().local_planner.att_gain == att0 + 1.25
    # switching with the scenario's own parameters: undo puts the tuned ones back on the new map
    assert studio._sessions.set_keep_params(USE_SCENARIO)
    other = next(e.label for e in studio._core.entries if e.label != studio._core.entry.label)
    assert studio.load_entry(other)
    assert studio._core.entry.label == other
    assert studio.current_params().local_planner.att_gain != att0 + 1.25
    h.undo().result(5)
    assert studio.current_params().local_planner.att_gain == att0 + 1.25
    h.redo().result(5)
    assert studio.current_params().local_planner.att_gain != att0 + 1.25
    studio._sessions.set_keep_params(KEEP_TUNED)
