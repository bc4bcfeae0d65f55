"""Golden tests of the three real map loaders' pixel rules (planner/world/maps/loader_rules.py).

Each loader is transcribed here a second time, per pixel and statement by statement from its
C++ source (ROS 1 map_server noetic ``image_loader.cpp``; Nav2 ``map_io.cpp`` on humble, and
the Eigen version of jazzy >= 1.3.7 / kilted / rolling), with the same IEEE operations (double,
or numpy float32 where the source computes in float). The vectorised loader must agree with
the transcription on every pixel of a 256-level grey ramp at several threshold pairs, in every
mode, with and without negate, on RGB and RGBA images and on pixels exactly at a threshold;
hand-derived boundaries pin the transcription itself.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from planner.world.maps import load_map_yaml
from planner.world.maps.loader_rules import SEMANTICS, pixels_to_occupancy, resolve_semantics

F32 = np.float32


def _i8(v: int) -> int:
    """An unsigned char stored into an int8 array (C's wrap-around)."""
    v &= 0xFF
    return v - 256 if v >= 128 else v


def ref_ros1(px: tuple[int, ...], mode: str, negate: bool, occ_th: float, free_th: float) -> int:
    n = len(px)
    n_avg = n if (mode == "trinary" or n != 4) else n - 1
    color_avg = sum(px[:n_avg]) / float(n_avg)
    alpha = 1 if n == 1 else px[n - 1]
    if negate:
        color_avg = 255 - color_avg
    if mode == "raw":
        return _i8(int(color_avg))
    occ = (255 - color_avg) / 255.0
    if occ > occ_th:
        return 100
    if occ < free_th:
        return 0
    if mode == "trinary" or alpha < 1.0:
        return -1
    ratio = (occ - free_th) / (occ_th - free_th)
    return _i8(int(1 + 98 * ratio))


def ref_humble(px: tuple[int, ...], mode: str, negate: bool, occ_th: float, free_th: float) -> int:
    q = [257 * v for v in (px * 3 if len(px) == 1 else px[:3])]
    has_alpha = len(px) == 4
    if mode == "trinary" and has_alpha:
        q.append(257 * px[3])  # MaxRGB - opacity
    total = 0.0
    for c in q:
        total += c
    shade = (total / len(q)) / 65535.0
    occ = shade if negate else 1.0 - shade
    if mode == "trinary":
        if occ_th < occ:
            return 100
        if occ < free_th:
            return 0
        return -1
    if mode == "scale":
        if has_alpha and px[3] != 255:
            return -1
        if occ_th < occ:
            return 100
        if occ < free_th:
            return 0
        return int(np.rint((occ - free_th) / (occ_th - free_th) * 100.0))
    pct = math.floor(shade * 255 + 0.5)
    return int(pct) if 0 <= pct <= 100 else -1


def ref_jazzy(px: tuple[int, ...], mode: str, negate: bool, occ_th: float, free_th: float) -> int:
    if len(px) == 1:
        grey = px[0]
    else:
        r, g, b = (257 * v for v in px[:3])
        grey = ((306 * r + 601 * g + 117 * b) >> 10) // 257
    if mode == "raw":
        v = _i8(grey)
        return v if 0 <= v <= 100 else -1
    norm = F32(grey) / F32(255.0)
    if not negate:
        norm = F32(1.0) - norm
    cell = -1
    if norm >= F32(occ_th):
        cell = 100
    if norm <= F32(free_th):
        cell = 0
    if mode == "scale" and F32(free_th) < norm < F32(occ_th):
        scaled = ((norm - F32(free_th)) / F32(occ_th - free_th)) * F32(100.0)
        cell = int(math.floor(float(scaled) + 0.5))
    if len(px) == 4 and px[3] < 255:
        cell = -1
    return cell


REF = {"ros1": ref_ros1, "nav2-humble": ref_humble, "nav2-jazzy": ref_jazzy}
THRESHOLDS = [(0.65, 0.196), (0.6, 0.2), (0.65, 0.25), (0.8, 0.1), (0.51, 0.49)]
MODES = ["trinary", "scale", "raw"]
RAMP = np.arange(256, dtype=np.uint8).reshape(1, 256, 1)


def _loader(px: np.ndarray, semantics: str, mode: str, negate: bool, th: tuple) -> np.ndarray:
    return pixels_to_occupancy(
        px,
        mode=mode,
        negate=negate,
        occupied_thresh=th[0],
        free_thresh=th[1],
        semantics=semantics,  # type: ignore[arg-type]
    )


def _reference(px: np.ndarray, semantics: str, mode: str, negate: bool, th: tuple) -> np.ndarray:
    h, w, _ = px.shape
    ref = REF[semantics]
    return np.array(
        [
            [ref(tuple(int(c) for c in px[y, x]), mode, negate, *th) for x in range(w)]
            for y in range(h)
        ]
    )


@pytest.mark.parametrize("semantics", SEMANTICS)
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("negate", [False, True])
@pytest.mark.parametrize("th", THRESHOLDS)
def test_grey_ramp_matches_the_transcribed_loader(
    semantics: str, mode: str, negate: bool, th: tuple
) -> None:
    got = _loader(RAMP, semantics, mode, negate, th)
    np.testing.assert_array_equal(got, _reference(RAMP, semantics, mode, negate, th))


def _colour_pixels(alpha: bool) -> np.ndarray:
    rng = np.random.default_rng(14)
    n = 512
    rgb = rng.integers(0, 256, size=(n, 3))
    rgb[:64] = rgb[:64, :1]  # some grey pixels
    rgb[64:96, 2] = 0  # blue 0: ROS 1 reads it as alpha 0 in scale mode
    if not alpha:
        return rgb.astype(np.uint8).reshape(1, n, 3)
    a = rng.choice([0, 1, 128, 254, 255, 255, 255], size=(n, 1))
    return np.concatenate([rgb, a], axis=1).astype(np.uint8).reshape(1, n, 4)


@pytest.mark.parametrize("semantics", SEMANTICS)
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("negate", [False, True])
@pytest.mark.parametrize("alpha", [False, True], ids=["rgb", "rgba"])
def test_rgb_and_rgba_match_the_transcribed_loader(
    semantics: str, mode: str, negate: bool, alpha: bool
) -> None:
    px = _colour_pixels(alpha)
    th = (0.65, 0.196)
    np.testing.assert_array_equal(
        _loader(px, semantics, mode, negate, th), _reference(px, semantics, mode, negate, th)
    )


# ----------------------------------------------------------------- hand-derived pins


def _classes(semantics: str, th: tuple, mode: str = "trinary", negate: bool = False) -> list:
    return _loader(RAMP, semantics, mode, negate, th)[0].tolist()


def test_default_thresholds_boundaries() -> None:
    """0.65 / 0.196: occupied for grey <= 89 ((255-89)/255 = 0.651), free for grey >= 205
    under Nav2 Jazzy only if 50/255 = 0.19608 <= float(0.196): it is not, so free from 206
    ((255-206)/255 = 0.192) in all three."""
    for sem in SEMANTICS:
        c = _classes(sem, (0.65, 0.196))
        assert c[:90] == [100] * 90 and c[90] == -1, sem
        assert c[205] == -1 and c[206:] == [0] * 50, sem


def test_exact_threshold_pixels() -> None:
    """Grey 102 has occupancy 153/255 = 0.6 and grey 204 has 51/255 = 0.2 exactly (in real
    numbers): ROS 1 computes (255 - 204) / 255 = 0.2 and compares strictly (unknown); Humble
    computes 1 - 204/255 = 0.19999999999999996 (< 0.2: free) and 1 - 102/255 = 0.6 (not
    > 0.6: unknown); Jazzy compares inclusively in float (occupied / free)."""
    th = (0.6, 0.2)
    for sem, want in (("ros1", (-1, -1)), ("nav2-humble", (-1, 0)), ("nav2-jazzy", (100, 0))):
        c = _classes(sem, th)
        assert (c[102], c[204]) == want, sem
        assert c[101] == 100 and c[205] == 0, sem


def test_scale_rounding_differs_by_loader() -> None:
    """Grey 140 at 0.6 / 0.2: r = (115/255 - 0.2) / 0.4 = 0.6275: ROS 1 trunc(1 + 98 r) = 62,
    Humble rint(100 r) = 63, Jazzy round(100 r) = 63."""
    th = (0.6, 0.2)
    got = {sem: _classes(sem, th, "scale")[140] for sem in SEMANTICS}
    assert got == {"ros1": 62, "nav2-humble": 63, "nav2-jazzy": 63}


def test_raw_and_negate_pins() -> None:
    assert _classes("ros1", (0.65, 0.196), "raw")[101:130:14] == [101, 115, 129 - 256]
    assert _classes("ros1", (0.65, 0.196), "raw", negate=True)[255] == 0
    for sem in ("nav2-humble", "nav2-jazzy"):
        raw = _classes(sem, (0.65, 0.196), "raw")
        assert raw[:101] == list(range(101)) and set(raw[101:]) == {-1}, sem
        assert _classes(sem, (0.65, 0.196), "raw", negate=True) == raw, sem  # negate ignored


def test_ros1_reads_blue_as_alpha_in_scale_mode() -> None:
    # all three average 140 (occupancy 0.45, between 0.2 and 0.6)
    px = np.array([[[140, 140, 140], [200, 220, 0], [200, 219, 1]]], np.uint8)
    out = _loader(px, "ros1", "scale", False, (0.6, 0.2))[0].tolist()
    assert out[1] == -1 and out[0] > 0 and out[2] > 0


def test_semantics_names() -> None:
    assert resolve_semantics("nav2") == "nav2-jazzy"
    assert resolve_semantics("ROS1") == "ros1"
    with pytest.raises(ValueError, match="ros1, nav2-humble, nav2-jazzy"):
        resolve_semantics("nav2-iron")


def test_load_map_yaml_uses_the_chosen_semantics(tmp_path: Path) -> None:
    Image.fromarray(np.array([[102, 204]], np.uint8), mode="L").save(tmp_path / "m.pgm")
    doc = {
        "image": "m.pgm",
        "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.6,
        "free_thresh": 0.2,
    }
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(doc))
    ros1 = load_map_yaml(tmp_path / "m.yaml", semantics="ros1", strict=True)
    jazzy = load_map_yaml(tmp_path / "m.yaml", semantics="nav2-jazzy", strict=True)
    assert ros1.grid.data.tolist() == [[-1, -1]] and ros1.meta["semantics"] == "ros1"
    assert jazzy.grid.data.tolist() == [[100, 0]]


def _exact_map(tmp_path: Path, **extra: object) -> Path:
    """A 40 x 40 free map at 0.1 m with pixel (row 1, col 1) at 102 (occupancy exactly 0.6):
    grid cell [38, 1]."""
    px = np.full((40, 40), 254, np.uint8)
    px[1, 1] = 102
    Image.fromarray(px, mode="L").save(tmp_path / "exact.pgm")
    doc = {"image": "exact.pgm", "resolution": 0.1, "origin": [0.0, 0.0, 0.0]}
    doc.update({"negate": 0, "occupied_thresh": 0.6, "free_thresh": 0.2})
    doc.update(extra)
    doc = {k: v for k, v in doc.items() if v is not None}
    (tmp_path / "exact.yaml").write_text(yaml.safe_dump(doc))
    return tmp_path / "exact.yaml"


def test_scenario_map_semantics_and_strict(tmp_path: Path) -> None:
    from planner.errors import ScenarioError
    from planner.sim.scenario import load_scenario, load_target

    _exact_map(tmp_path)
    sc_doc = {"map": "exact.yaml", "start": [1.0, 1.0], "goal": [3.0, 3.0]}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump({**sc_doc, "map_semantics": "ros1"}))
    sc = load_scenario(tmp_path / "s.yaml")
    assert sc.map.grid.data[38, 1] == -1 and sc.map.meta["semantics"] == "ros1"
    assert "map_semantics: ros1" in sc.to_yaml()
    jazzy = load_target(tmp_path / "s.yaml", map_semantics="nav2-jazzy")
    assert jazzy.map.grid.data[38, 1] == 100
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump({**sc_doc, "map_semantics": "iron"}))
    with pytest.raises(ScenarioError, match="map_semantics.*ros1, nav2-humble, nav2-jazzy"):
        load_scenario(tmp_path / "bad.yaml")
    _exact_map(tmp_path, negate=None)
    (tmp_path / "strict.yaml").write_text(yaml.safe_dump({**sc_doc, "map_strict": True}))
    with pytest.raises(ScenarioError, match="missing required key.*'negate'"):
        load_scenario(tmp_path / "strict.yaml")


def test_cli_map_semantics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from planner.cli.main import main

    yaml_path = _exact_map(tmp_path)
    out = tmp_path / "p.json"
    argv = ["plan", str(yaml_path), "--start", "1.0,1.0", "--goal", "3.0,3.0"]
    assert main([*argv, "--map-semantics", "nav2-humble", "--json", str(out)]) == 0
    _exact_map(tmp_path, free_thresh=None)
    assert main([*argv, "--strict-map"]) != 0
    err = capsys.readouterr().err
    assert "free_thresh" in err and "Traceback" not in err
    with pytest.raises(SystemExit):
        main([*argv, "--map-semantics", "nav2-iron"])
    assert "ros1" in capsys.readouterr().err
