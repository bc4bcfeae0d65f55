"""Tests for planner.world.maps (map_server YAML/image, Moving AI) and planner.world.mapgen."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

REPO_ROOT = Path(__file__).resolve().parents[2]
if str(REPO_ROOT) not in sys.path:  # the project is not installed into the venv
    sys.path.insert(0, str(REPO_ROOT))

from planner.errors import MapLoadError, ParameterError  # noqa: E402
from planner.world.grid import OccupancyGrid  # noqa: E402
from planner.world.mapgen import SUGGESTED_POSES, build_maps  # noqa: E402
from planner.world.maps import (  # noqa: E402
    LoadedMap,
    MapWarning,
    ScenarioQuery,
    load_map_bytes,
    load_map_yaml,
    load_movingai_map,
    load_movingai_map_text,
    load_movingai_scen,
    load_movingai_scen_text,
    save_map,
)

BENCH = Path(__file__).resolve().parents[3] / "shared" / "bench-data"
FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ---------------------------------------------------------------------------------------------
# helpers


def write_image(path: Path, pixels: np.ndarray, mode: str | None = None) -> Path:
    arr = np.asarray(pixels, dtype=np.uint8)
    if mode is None:
        mode = {2: "L", 3: {3: "RGB", 4: "RGBA"}.get(arr.shape[-1], "")}[arr.ndim] or "L"
    Image.fromarray(arr, mode=mode).save(path)
    return path


def write_yaml(
    folder: Path, image: str = "map.pgm", name: str = "map.yaml", **fields: object
) -> Path:
    doc: dict[str, object] = {
        "image": image,
        "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    doc.update(fields)
    doc = {k: v for k, v in doc.items() if v is not _DROP}
    path = folder / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


_DROP = object()


def load_pixels(
    tmp_path: Path,
    pixels: np.ndarray,
    *,
    semantics: str = "nav2-jazzy",
    suffix: str = ".png",
    **fields,
) -> LoadedMap:
    img = write_image(tmp_path / f"map{suffix}", pixels)
    return load_map_yaml(write_yaml(tmp_path, image=img.name, **fields), semantics=semantics)


def codes(loaded: LoadedMap) -> list[str]:
    return [w.code for w in loaded.warnings]


def pgm_bytes(pixels: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode="L").save(buf, format="PPM")
    return buf.getvalue()


def png_bytes(pixels: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


VALID_YAML = b"image: x.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"


# ---------------------------------------------------------------------------------------------
# pixel -> occupancy


def test_row_flip_black_top_left_lands_in_top_grid_row(tmp_path: Path) -> None:
    pixels = np.full((2, 3), 254, np.uint8)
    pixels[0, 0] = 0  # image row 0 is the top
    loaded = load_pixels(tmp_path, pixels, suffix=".pgm")
    expected = np.zeros((2, 3), np.int8)
    expected[1, 0] = 100  # grid row H-1 is the top
    np.testing.assert_array_equal(loaded.grid.data, expected)
    assert loaded.grid.resolution == 0.05
    assert loaded.meta["mode"] == "trinary"
    assert loaded.image_path == tmp_path / "map.pgm"
    assert loaded.yaml_path == tmp_path / "map.yaml"


def test_negate_swaps_black_and_white(tmp_path: Path) -> None:
    pixels = np.array([[0, 255, 205]], np.uint8)
    plain = load_pixels(tmp_path, pixels).grid.data
    neg = load_pixels(tmp_path, pixels, negate=1).grid.data
    np.testing.assert_array_equal(plain, [[100, 0, -1]])
    # negated: 0 -> avg 255 free, 255 -> avg 0 occupied, 205 -> avg 50 -> occ 0.80 occupied
    np.testing.assert_array_equal(neg, [[0, 100, 100]])
    assert load_pixels(tmp_path, pixels, negate=True).meta["negate"] is True


@pytest.mark.parametrize(
    ("semantics", "expected"),
    [
        # pixels:    101   102  150   204  205
        ("ros1", [100, -1, -1, -1, 0]),
        ("nav2", [100, 100, -1, 0, 0]),
    ],
)
def test_trinary_threshold_boundaries(tmp_path: Path, semantics: str, expected: list[int]) -> None:
    assert (255 - 102) / 255 == 0.6 and (255 - 204) / 255 == 0.2  # exactly at the thresholds
    pixels = np.array([[101, 102, 150, 204, 205]], np.uint8)
    loaded = load_pixels(
        tmp_path, pixels, semantics=semantics, occupied_thresh=0.6, free_thresh=0.2
    )
    np.testing.assert_array_equal(loaded.grid.data, [expected])


@pytest.mark.parametrize(
    ("semantics", "expected"),
    [
        # pixels: 0    102  140  153  204  255
        ("ros1", [100, 99, 62, 50, 1, 0]),
        ("nav2", [100, 100, 63, 50, 0, 0]),
    ],
)
def test_scale_mode(tmp_path: Path, semantics: str, expected: list[int]) -> None:
    pixels = np.array([[0, 102, 140, 153, 204, 255]], np.uint8)
    loaded = load_pixels(
        tmp_path,
        pixels,
        semantics=semantics,
        mode="scale",
        occupied_thresh=0.6,
        free_thresh=0.2,
    )
    np.testing.assert_array_equal(loaded.grid.data, [expected])


@pytest.mark.parametrize(
    ("semantics", "expected"),
    [
        # white a=128, grey a=0, grey a=255, black a=0, white a=255
        ("ros1", [0, -1, 62, 100, 0]),
        ("nav2", [-1, -1, 63, -1, 0]),
    ],
)
def test_scale_mode_alpha(tmp_path: Path, semantics: str, expected: list[int]) -> None:
    pixels = np.array(
        [[[255, 255, 255, 128], [140, 140, 140, 0], [140, 140, 140, 255], [0, 0, 0, 0], [255] * 4]],
        np.uint8,
    )
    loaded = load_pixels(
        tmp_path,
        pixels,
        semantics=semantics,
        mode="scale",
        occupied_thresh=0.6,
        free_thresh=0.2,
    )
    np.testing.assert_array_equal(loaded.grid.data, [expected])


@pytest.mark.parametrize(
    ("semantics", "expected"),
    [
        ("ros1", [-1, 100, 100, 0]),
        ("nav2-humble", [-1, 100, 100, 0]),
        ("nav2-jazzy", [-1, -1, 100, 0]),
    ],
)
def test_trinary_alpha(tmp_path: Path, semantics: str, expected: list[int]) -> None:
    # ROS 1 and Humble average alpha in: transparent white: avg (3*255 + 0)/4 = 191.25 ->
    # occ 0.25 -> unknown; transparent black: avg 0 -> occupied; opaque black: avg 63.75 ->
    # occ 0.75 -> occupied. Jazzy: any alpha < 255 is unknown.
    pixels = np.array([[[255, 255, 255, 0], [0, 0, 0, 0], [0, 0, 0, 255], [255] * 4]], np.uint8)
    loaded = load_pixels(tmp_path, pixels, semantics=semantics)
    np.testing.assert_array_equal(loaded.grid.data, [expected])


@pytest.mark.parametrize(
    ("semantics", "expected", "negated", "n_odd"),
    [
        # ROS 1 keeps 101..127, wraps 128..255 negative (255 -> -1) and applies negate
        ("ros1", [0, 50, 100, 101, 127, -128, -1], [0, 50, 100, -1], 3),
        # Nav2: outside 0..100 -> unknown; negate is ignored in raw mode
        ("nav2-humble", [0, 50, 100, -1, -1, -1, -1], [-1, -1, -1, 0], 4),
        ("nav2-jazzy", [0, 50, 100, -1, -1, -1, -1], [-1, -1, -1, 0], 4),
    ],
)
def test_raw_mode(
    tmp_path: Path, semantics: str, expected: list[int], negated: list[int], n_odd: int
) -> None:
    pixels = np.array([[0, 50, 100, 101, 127, 128, 255]], np.uint8)
    loaded = load_pixels(tmp_path, pixels, semantics=semantics, mode="raw")
    np.testing.assert_array_equal(loaded.grid.data, [expected])
    assert "raw_out_of_range" in codes(loaded)
    msg = next(w.message for w in loaded.warnings if w.code == "raw_out_of_range")
    assert f"{n_odd} pixel" in msg
    neg = load_pixels(
        tmp_path,
        np.array([[255, 205, 155, 0]], np.uint8),
        semantics=semantics,
        mode="raw",
        negate=1,
    )
    np.testing.assert_array_equal(neg.grid.data, [negated])


def test_raw_mode_rounding_differs(tmp_path: Path) -> None:
    pixels = np.array([[[10, 11, 11]]], np.uint8)  # avg 10.67
    ros1 = load_pixels(tmp_path, pixels, semantics="ros1", mode="raw")
    humble = load_pixels(tmp_path, pixels, semantics="nav2-humble", mode="raw")
    jazzy = load_pixels(tmp_path, pixels, semantics="nav2-jazzy", mode="raw")
    assert ros1.grid.data[0, 0] == 10  # mean truncated
    assert humble.grid.data[0, 0] == 11  # mean rounded
    assert jazzy.grid.data[0, 0] == 10  # Rec. 601 luma in Q16, truncated


def test_rgb_grey_averaging_and_colour_warning(tmp_path: Path) -> None:
    grey = np.array([[[0, 0, 0], [254, 254, 254]]], np.uint8)
    loaded = load_pixels(tmp_path, grey)
    np.testing.assert_array_equal(loaded.grid.data, [[100, 0]])
    assert "colour_image" not in codes(loaded)
    colour = np.array([[[255, 0, 0], [254, 254, 254], [0, 0, 255]]], np.uint8)
    loaded = load_pixels(tmp_path, colour)
    assert "colour_image" in codes(loaded)
    assert "2 pixel" in loaded.warnings[codes(loaded).index("colour_image")].message
    # red: avg 85 -> occ 0.667 -> occupied
    assert loaded.grid.data[0, 0] == 100


def test_palette_bilevel_and_la_images(tmp_path: Path) -> None:
    base = Image.fromarray(np.array([[0, 254], [205, 254]], np.uint8), mode="L")
    for mode, suffix in (("P", ".png"), ("1", ".png"), ("1", ".pbm"), ("LA", ".png")):
        img_path = tmp_path / f"m_{mode}{suffix}"
        base.convert(mode).save(img_path)
        loaded = load_map_yaml(write_yaml(tmp_path, image=img_path.name))
        assert loaded.grid.data.shape == (2, 2)
        assert loaded.grid.data[1, 0] == 100  # top-left black
        assert loaded.grid.data[1, 1] == 0
        assert "colour_image" not in codes(loaded)
    la = np.array([[[0, 255], [254, 255]]], np.uint8)
    Image.fromarray(la, mode="LA").save(tmp_path / "la.png")
    loaded = load_map_yaml(write_yaml(tmp_path, image="la.png"))
    np.testing.assert_array_equal(loaded.grid.data, [[100, 0]])


def test_bmp_and_absolute_image_path(tmp_path: Path) -> None:
    sub = tmp_path / "elsewhere"
    sub.mkdir()
    img = write_image(sub / "map.bmp", np.array([[0, 254]], np.uint8))
    loaded = load_map_yaml(write_yaml(tmp_path, image=str(img.resolve())))
    np.testing.assert_array_equal(loaded.grid.data, [[100, 0]])
    assert loaded.image_path == img.resolve()


def test_defaults_and_meta(tmp_path: Path) -> None:
    write_image(tmp_path / "map.pgm", np.array([[0, 254]], np.uint8))
    path = tmp_path / "map.yaml"
    path.write_text("image: map.pgm\nresolution: 5e-2\norigin: [1, -2]\n")
    loaded = load_map_yaml(path)
    assert loaded.meta == {
        "image": "map.pgm",
        "resolution": 0.05,
        "origin": (1.0, -2.0, 0.0),
        "negate": False,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "trinary",
        "semantics": "nav2-jazzy",
    }
    assert loaded.grid.origin == (1.0, -2.0, 0.0)
    assert codes(loaded) == ["missing_keys"]
    assert "'negate', 'occupied_thresh', 'free_thresh'" in loaded.warnings[0].message
    with pytest.raises(MapLoadError, match="missing required key.*'negate'"):
        load_map_yaml(path, strict=True)
    assert str(path) in loaded.grid.source


# ---------------------------------------------------------------------------------------------
# warnings


@pytest.mark.parametrize("semantics", ["ros1", "nav2"])
def test_unknown_as_free_warning(tmp_path: Path, semantics: str) -> None:
    pixels = np.array([[205, 205, 205, 254, 0]], np.uint8)
    loose = load_pixels(tmp_path, pixels, semantics=semantics, free_thresh=0.25)
    assert codes(loose) == ["unknown_as_free"]
    assert "3 pixel" in loose.warnings[0].message
    np.testing.assert_array_equal(loose.grid.data, [[0, 0, 0, 0, 100]])
    strict = load_pixels(tmp_path, pixels, semantics=semantics, free_thresh=0.196)
    assert codes(strict) == []
    np.testing.assert_array_equal(strict.grid.data, [[-1, -1, -1, 0, 100]])


def test_unknown_as_free_boundary_depends_on_semantics(tmp_path: Path) -> None:
    # free_thresh exactly the occupancy of grey 205: free under nav2 (<=), not under ros1 (<)
    ft = (255 - 205) / 255
    pixels = np.array([[205, 254]], np.uint8)
    nav2 = load_pixels(tmp_path, pixels, semantics="nav2", free_thresh=ft)
    ros1 = load_pixels(tmp_path, pixels, semantics="ros1", free_thresh=ft)
    assert "unknown_as_free" in codes(nav2) and nav2.grid.data[0, 0] == 0
    assert "unknown_as_free" not in codes(ros1) and ros1.grid.data[0, 0] == -1


def test_unknown_as_free_warns_even_without_grey_pixels(tmp_path: Path) -> None:
    loaded = load_pixels(tmp_path, np.array([[254, 0]], np.uint8), free_thresh=0.25)
    assert codes(loaded) == ["unknown_as_free"]
    assert "0 pixel" in loaded.warnings[0].message


def test_origin_yaw_resolution_and_content_warnings(tmp_path: Path) -> None:
    px = np.array([[0, 254]], np.uint8)
    assert "origin_yaw" in codes(load_pixels(tmp_path, px, origin=[0, 0, 0.5]))
    assert "resolution" in codes(load_pixels(tmp_path, px, resolution=0.001))
    assert "resolution" in codes(load_pixels(tmp_path, px, resolution=2.0))
    assert "resolution" not in codes(load_pixels(tmp_path, px, resolution=1.0))
    assert codes(load_pixels(tmp_path, np.zeros((2, 2), np.uint8))) == ["empty_map"]
    assert codes(load_pixels(tmp_path, np.full((2, 2), 205, np.uint8))) == ["all_unknown"]
    assert "origin_missing" in codes(load_pixels(tmp_path, px, origin=_DROP))
    for w in load_pixels(tmp_path, px, origin=[0, 0, 0.5]).warnings:
        assert isinstance(w, MapWarning) and w.message


# ---------------------------------------------------------------------------------------------
# errors


def _err(path: Path, **kw) -> str:
    with pytest.raises(MapLoadError) as info:
        load_map_yaml(path, **kw)
    return str(info.value)


def test_error_missing_yaml(tmp_path: Path) -> None:
    msg = _err(tmp_path / "nope.yaml")
    assert "nope.yaml" in msg and "not found" in msg
    assert "directory" in _err(tmp_path)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("image: [unclosed\n", "not valid YAML at line 2"),
        ("- a\n- b\n", "mapping"),
        ("just a string\n", "mapping"),
        ("", "mapping"),
        ("resolution: 0.05\n", "'image'"),
        ("image: map.pgm\n", "'resolution'"),
        ("image: map.pgm\nresolution: abc\n", "'resolution'"),
        ("image: map.pgm\nresolution: 0\n", "positive"),
        ("image: map.pgm\nresolution: -1\n", "positive"),
        ("image: map.pgm\nresolution: .nan\n", "positive"),
        ("image: map.pgm\nresolution: .inf\n", "positive"),
        ("image: map.pgm\nresolution: true\n", "'resolution'"),
        ("image: 3\nresolution: 0.05\n", "'image'"),
        ("image: map.pgm\nresolution: 0.05\norigin: [1]\n", "'origin'"),
        ("image: map.pgm\nresolution: 0.05\norigin: [1, 2, 3, 4]\n", "'origin'"),
        ("image: map.pgm\nresolution: 0.05\norigin: abc\n", "'origin'"),
        ("image: map.pgm\nresolution: 0.05\norigin: [a, b]\n", "'origin'"),
        ("image: map.pgm\nresolution: 0.05\norigin: [.nan, 0, 0]\n", "'origin'"),
        ("image: map.pgm\nresolution: 0.05\nnegate: 2\n", "'negate'"),
        ("image: map.pgm\nresolution: 0.05\noccupied_thresh: -0.1\n", "'occupied_thresh'"),
        ("image: map.pgm\nresolution: 0.05\noccupied_thresh: 1.5\n", "'occupied_thresh'"),
        ("image: map.pgm\nresolution: 0.05\nfree_thresh: .nan\n", "'free_thresh'"),
        ("image: map.pgm\nresolution: 0.05\nfree_thresh: x\n", "'free_thresh'"),
        (
            "image: map.pgm\nresolution: 0.05\nfree_thresh: 0.7\noccupied_thresh: 0.6\n",
            "smaller than occupied_thresh",
        ),
        (
            "image: map.pgm\nresolution: 0.05\nfree_thresh: 0.5\noccupied_thresh: 0.5\n",
            "smaller than occupied_thresh",
        ),
        ("image: map.pgm\nresolution: 0.05\nmode: fancy\n", "unknown 'mode'"),
        ("image: map.pgm\nresolution: 0.05\nwidth: 3\n", "width"),
        ("image: map.pgm\nresolution: 0.05\nheight: 7\n", "height"),
        ("image: map.pgm\nresolution: 0.05\nwidth: -2\n", "width"),
        ("image: map.pgm\nresolution: 0.05\n\xff\n", "YAML"),
    ],
)
def test_yaml_errors_name_file_and_problem(tmp_path: Path, text: str, problem: str) -> None:
    write_image(tmp_path / "map.pgm", np.array([[0, 254]], np.uint8))
    path = tmp_path / "bad.yaml"
    path.write_bytes(text.encode("latin-1"))
    msg = _err(path)
    assert str(path) in msg
    assert problem in msg


def test_yaml_with_matching_width_height_loads(tmp_path: Path) -> None:
    write_image(tmp_path / "map.pgm", np.array([[0, 254]], np.uint8))
    path = write_yaml(tmp_path, width=2, height=1)
    assert load_map_yaml(path).grid.data.shape == (1, 2)


def test_error_missing_image_file(tmp_path: Path) -> None:
    path = write_yaml(tmp_path, image="missing.pgm")
    msg = _err(path)
    assert str(path) in msg and "missing.pgm" in msg and "not found" in msg
    (tmp_path / "adir.pgm").mkdir()
    assert "is a directory" in _err(write_yaml(tmp_path, image="adir.pgm"))


def test_error_truncated_and_corrupt_images(tmp_path: Path) -> None:
    full = png_bytes(np.arange(64 * 64, dtype=np.uint32).reshape(64, 64) % 251)
    (tmp_path / "trunc.png").write_bytes(full[: len(full) // 2])
    msg = _err(write_yaml(tmp_path, image="trunc.png"))
    assert "trunc.png" in msg and "corrupt" in msg
    pgm = pgm_bytes(np.zeros((10, 10), np.uint8))
    (tmp_path / "trunc.pgm").write_bytes(pgm[:-20])
    msg = _err(write_yaml(tmp_path, image="trunc.pgm"))
    assert "trunc.pgm" in msg and ("corrupt" in msg or "truncated" in msg)
    (tmp_path / "junk.pgm").write_bytes(b"this is not an image at all")
    msg = _err(write_yaml(tmp_path, image="junk.pgm"))
    assert "junk.pgm" in msg and "PGM" in msg
    (tmp_path / "empty.png").write_bytes(b"")
    assert "empty.png" in _err(write_yaml(tmp_path, image="empty.png"))
    # a JPEG is a valid image but not a supported map format
    Image.new("L", (4, 4)).save(tmp_path / "map.jpg")
    assert "map.jpg" in _err(write_yaml(tmp_path, image="map.jpg"))


def test_error_unsupported_mode(tmp_path: Path) -> None:
    Image.fromarray(np.zeros((2, 2), np.uint16)).save(tmp_path / "deep.png")
    msg = _err(write_yaml(tmp_path, image="deep.png"))
    assert "deep.png" in msg and "unsupported image mode" in msg
    Image.new("CMYK", (2, 2)).save(tmp_path / "cmyk.tif")
    assert "cmyk.tif" in _err(write_yaml(tmp_path, image="cmyk.tif"))


def test_error_too_many_pixels(tmp_path: Path) -> None:
    write_image(tmp_path / "map.pgm", np.zeros((2, 3), np.uint8))
    msg = _err(write_yaml(tmp_path), max_pixels=5)
    assert "map.pgm" in msg and "3x2" in msg and "max_pixels=5" in msg
    assert load_map_yaml(write_yaml(tmp_path), max_pixels=6).grid.data.shape == (2, 3)


def test_huge_header_is_refused_without_decoding(tmp_path: Path) -> None:
    # a PGM header claiming 12000 x 10000 pixels: past Pillow's DecompressionBombWarning limit
    # (which must not leak out as a warning) but caught by our own max_pixels check
    (tmp_path / "huge.pgm").write_bytes(b"P5\n12000 10000\n255\n" + b"\x00" * 100)
    msg = _err(write_yaml(tmp_path, image="huge.pgm"))
    assert "huge.pgm" in msg and "12000x10000" in msg and "max_pixels" in msg
    # beyond twice Pillow's limit, Pillow refuses at open; still a MapLoadError
    (tmp_path / "huger.pgm").write_bytes(b"P5\n20000 20000\n255\n" + b"\x00" * 100)
    msg = _err(write_yaml(tmp_path, image="huger.pgm"))
    assert "huger.pgm" in msg and "too many pixels" in msg


def test_bad_options_are_value_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="semantics"):
        load_map_yaml(tmp_path / "x.yaml", semantics="ros3")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="max_pixels"):
        load_map_yaml(tmp_path / "x.yaml", max_pixels=0)


# ---------------------------------------------------------------------------------------------
# bytes uploads


def test_load_map_bytes() -> None:
    pixels = np.array([[0, 254], [205, 254]], np.uint8)
    loaded = load_map_bytes(
        b"image: ignored.png\nresolution: 0.1\norigin: [1, 2, 0]\n",
        pgm_bytes(pixels),
        image_name="upload.pgm",
    )
    np.testing.assert_array_equal(loaded.grid.data, [[-1, 0], [100, 0]])
    assert loaded.yaml_path is None and loaded.image_path is None
    assert loaded.grid.origin == (1.0, 2.0, 0.0)
    # the image key is optional for uploads
    assert load_map_bytes(b"resolution: 0.1\n", pgm_bytes(pixels), image_name="u.pgm")


def test_load_map_bytes_errors_name_the_upload() -> None:
    with pytest.raises(MapLoadError, match="upload.png"):
        load_map_bytes(VALID_YAML, b"garbage", image_name="upload.png")
    with pytest.raises(MapLoadError, match="my.yaml.*resolution"):
        load_map_bytes(b"image: a\n", b"", image_name="u.png", yaml_name="my.yaml")
    with pytest.raises(MapLoadError, match="bytes"):
        load_map_bytes(VALID_YAML, "text", image_name="u.png")  # type: ignore[arg-type]
    with pytest.raises(MapLoadError, match="bytes, more than"):
        load_map_bytes(b"#" * (2 << 20), b"", image_name="u.png")


# ---------------------------------------------------------------------------------------------
# saving


def _trinary_grid() -> OccupancyGrid:
    data = np.zeros((4, 5), np.int8)
    data[0, :] = 100
    data[1, 2] = -1
    data[3, 4] = 100
    data[2, 0] = -1
    return OccupancyGrid(data, resolution=0.05, origin=(-1.5, 2.25, 0.0), source="t")


@pytest.mark.parametrize("semantics", ["ros1", "nav2"])
def test_save_load_round_trip(tmp_path: Path, semantics: str) -> None:
    grid = _trinary_grid()
    yaml_p, image_p = save_map(grid, tmp_path / "room.yaml")
    assert (yaml_p, image_p) == (tmp_path / "room.yaml", tmp_path / "room.pgm")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["room.pgm", "room.yaml"]
    loaded = load_map_yaml(yaml_p, semantics=semantics)
    np.testing.assert_array_equal(loaded.grid.data, grid.data)
    assert loaded.grid.origin == grid.origin
    assert loaded.grid.resolution == grid.resolution
    assert loaded.warnings == ()
    doc = yaml.safe_load(yaml_p.read_text())
    assert doc == {
        "image": "room.pgm",
        "mode": "trinary",
        "resolution": 0.05,
        "origin": [-1.5, 2.25, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    raw = image_p.read_bytes()
    assert raw.startswith(b"P5\n")
    body = np.frombuffer(raw[-20:], np.uint8).reshape(4, 5)
    # the image's first row is the grid's top row
    np.testing.assert_array_equal(body[0], [254, 254, 254, 254, 0])
    np.testing.assert_array_equal(body[3], [0, 0, 0, 0, 0])
    assert set(body.ravel()) == {0, 205, 254}


def test_save_intermediate_values_and_custom_name(tmp_path: Path) -> None:
    data = np.array([[0, 19, 20, 21, 64, 65, 100, -1]], np.int8)
    grid = OccupancyGrid(data, resolution=0.1)
    yaml_p, image_p = save_map(grid, tmp_path / "m.yaml", image_name="pic.pgm")
    assert image_p.name == "pic.pgm"
    loaded = load_map_yaml(yaml_p)
    # free up to round(0.196 * 100) = 20, occupied from 65
    np.testing.assert_array_equal(loaded.grid.data, [[0, 0, 0, -1, -1, 100, 100, -1]])


@given(
    data=st.lists(
        st.lists(st.sampled_from([-1, 0, 100]), min_size=1, max_size=6), min_size=1, max_size=6
    ).filter(lambda rows: len({len(r) for r in rows}) == 1),
    res=st.floats(0.01, 0.5),
    ox=st.floats(-100, 100),
    oy=st.floats(-100, 100),
)
@pytest.mark.slow
@FUZZ
def test_save_load_round_trip_property(data, res, ox, oy) -> None:
    grid = OccupancyGrid(np.array(data, np.int8), resolution=res, origin=(ox, oy, 0.0))
    with tempfile.TemporaryDirectory() as tmp:
        yaml_p, _ = save_map(grid, Path(tmp) / "g.yaml")
        for semantics in ("ros1", "nav2"):
            loaded = load_map_yaml(yaml_p, semantics=semantics)
            np.testing.assert_array_equal(loaded.grid.data, grid.data)
            assert loaded.grid.origin == grid.origin
            assert loaded.grid.resolution == grid.resolution


def test_save_overwrites_atomically(tmp_path: Path) -> None:
    save_map(_trinary_grid(), tmp_path / "a.yaml")
    grid2 = OccupancyGrid(np.zeros((2, 2), np.int8), resolution=0.1)
    save_map(grid2, tmp_path / "a.yaml")
    np.testing.assert_array_equal(load_map_yaml(tmp_path / "a.yaml").grid.data, grid2.data)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pgm", "a.yaml"]


def test_save_failure_on_yaml_replace_restores_everything(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "a.yaml").write_text("old yaml\n")
    (tmp_path / "a.pgm").write_bytes(b"old image")
    real_replace = os.replace

    def failing_replace(src, dst, *args, **kwargs):
        if Path(dst) == tmp_path / "a.yaml":
            raise OSError("disk full")
        return real_replace(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        save_map(_trinary_grid(), tmp_path / "a.yaml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pgm", "a.yaml"]
    assert (tmp_path / "a.yaml").read_text() == "old yaml\n"
    assert (tmp_path / "a.pgm").read_bytes() == b"old image"

    # and with nothing there before, nothing is left behind
    fresh = tmp_path / "fresh"
    fresh.mkdir()

    def failing_replace2(src, dst, *args, **kwargs):
        if Path(dst) == fresh / "b.yaml":
            raise OSError("disk full")
        return real_replace(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", failing_replace2)
    with pytest.raises(OSError):
        save_map(_trinary_grid(), fresh / "b.yaml")
    assert list(fresh.iterdir()) == []


def test_save_failure_on_image_replace_leaves_no_temp_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "a.pgm").write_bytes(b"old image")

    def failing_replace(src, dst, *args, **kwargs):
        raise OSError("read-only")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="read-only"):
        save_map(_trinary_grid(), tmp_path / "a.yaml")
    assert [p.name for p in tmp_path.iterdir()] == ["a.pgm"]
    assert (tmp_path / "a.pgm").read_bytes() == b"old image"


def test_save_rejects_bad_arguments(tmp_path: Path) -> None:
    grid = _trinary_grid()
    with pytest.raises(ParameterError, match="round-trip"):
        save_map(grid, tmp_path / "a.yaml", free_thresh=0.25)
    with pytest.raises(ParameterError, match="smaller"):
        save_map(grid, tmp_path / "a.yaml", free_thresh=0.7)
    with pytest.raises(ParameterError, match="between 0 and 1"):
        save_map(grid, tmp_path / "a.yaml", occupied_thresh=float("nan"))
    with pytest.raises(ParameterError, match="plain file name"):
        save_map(grid, tmp_path / "a.yaml", image_name="sub/a.pgm")
    with pytest.raises(ParameterError, match="plain file name"):
        save_map(grid, tmp_path / "a.yaml", image_name="a.yaml")
    with pytest.raises(ParameterError, match="finite"):
        save_map(OccupancyGrid(grid.data, 0.05, origin=(np.inf, 0, 0)), tmp_path / "a.yaml")
    assert list(tmp_path.iterdir()) == []


def test_save_odd_image_name_is_quoted(tmp_path: Path) -> None:
    yaml_p, image_p = save_map(_trinary_grid(), tmp_path / "a.yaml", image_name="my map: 1.pgm")
    assert image_p.name == "my map: 1.pgm"
    np.testing.assert_array_equal(load_map_yaml(yaml_p).grid.data, _trinary_grid().data)


# ---------------------------------------------------------------------------------------------
# Moving AI

TINY_MAP = "type octile\nheight 3\nwidth 4\nmap\n.@..\n..T.\nG.SW\n"


def test_movingai_map(tmp_path: Path) -> None:
    path = tmp_path / "tiny.map"
    path.write_text(TINY_MAP)
    grid = load_movingai_map(path)
    assert grid.resolution == 1.0 and grid.origin == (0.0, 0.0, 0.0)
    np.testing.assert_array_equal(
        grid.data,
        [[0, 0, 0, 100], [0, 0, 100, 0], [0, 100, 0, 0]],  # bottom row first
    )
    assert str(path) in grid.source
    crlf = load_movingai_map_text(TINY_MAP.replace("\n", "\r\n") + "\n\n")
    np.testing.assert_array_equal(crlf.data, grid.data)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (
            TINY_MAP.replace("..T.", "..X."),
            "line 6 (map row 1, column 2): invalid map character 'X'",
        ),
        (TINY_MAP.replace("..T.", "..é."), "invalid map character 'é'"),
        (TINY_MAP.replace("..T.", "..T"), "expected 4 characters"),
        (TINY_MAP.replace("G.SW\n", ""), "expected 3 map rows"),
        (TINY_MAP.replace("height 3\n", ""), "missing 'height'"),
        (TINY_MAP.replace("width 4", "width four"), "'width' must be a positive integer"),
        (TINY_MAP.replace("height 3", "height 0"), "'height' must be a positive integer"),
        (TINY_MAP.replace("map\n", ""), "header"),
        (TINY_MAP + "....\n", "unexpected text after"),
        ("", "missing 'map' line"),
    ],
)
def test_movingai_map_errors(tmp_path: Path, text: str, problem: str) -> None:
    path = tmp_path / "bad.map"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(MapLoadError) as info:
        load_movingai_map(path)
    assert str(path) in str(info.value)
    assert problem in str(info.value)


def test_movingai_file_errors(tmp_path: Path) -> None:
    with pytest.raises(MapLoadError, match="not found"):
        load_movingai_map(tmp_path / "none.map")
    with pytest.raises(MapLoadError, match="not found"):
        load_movingai_scen(tmp_path / "none.scen")
    (tmp_path / "bin.map").write_bytes(b"type octile\n\xff\xfe\n")
    with pytest.raises(MapLoadError, match="bin.map.*not text"):
        load_movingai_map(tmp_path / "bin.map")
    with pytest.raises(MapLoadError, match="directory"):
        load_movingai_map(tmp_path)


SCEN_V1 = (
    "version 1\n"
    "0\ttiny.map\t4\t3\t0\t0\t3\t1\t3.41421356\n"
    "1\tmaps/dir/tiny map.map\t4\t3\t1\t1\t1\t1\t0\n"
)
SCEN_OLD = "0 tiny.map 4 3 0 0 3 1 3.41421\n\n2 tiny.map 4 3 1 2 0 0 2.5\n"


def test_movingai_scen_version1_and_old(tmp_path: Path) -> None:
    (tmp_path / "v1.scen").write_text(SCEN_V1)
    (tmp_path / "old.scen").write_text(SCEN_OLD)
    v1 = load_movingai_scen(tmp_path / "v1.scen")
    old = load_movingai_scen(tmp_path / "old.scen")
    assert v1[0] == ScenarioQuery(0, "tiny.map", 4, 3, (0, 0), (3, 1), 3.41421356)
    assert v1[1].map_name == "maps/dir/tiny map.map" and v1[1].optimal_length == 0.0
    assert [q.bucket for q in old] == [0, 2]
    assert old[1].start == (1, 2) and old[1].optimal_length == 2.5
    assert v1[0].to_grid() == ((0, 2), (3, 1))
    assert v1[0].to_grid(10) == ((0, 9), (3, 8))
    assert load_movingai_scen_text("version 1.0\n") == []
    grid = load_movingai_map_text(TINY_MAP)
    for q in v1 + old:
        for ix, iy in q.to_grid(grid.height):
            assert grid.data[iy, ix] == 0


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("version 1\n0\ttiny.map\t4\t3\t0\t0\t3\n", "line 2: expected 9 columns"),
        ("version one\n", "line 1: bad version line"),
        ("0 tiny.map 4 3 0 0 3 x 1.0\n", "line 1: goal y must be an integer"),
        ("0 tiny.map 4 3 0 0 4 1 1.0\n", "line 1: goal (4, 1) is outside the 4x3 map"),
        ("\n\n0 tiny.map 4 3 0 -1 3 1 1.0\n", "line 3: start (0, -1) is outside"),
        ("0 tiny.map 0 3 0 0 3 1 1.0\n", "map size must be positive"),
        ("-1 tiny.map 4 3 0 0 3 1 1.0\n", "bucket must be >= 0"),
        ("0 tiny.map 4 3 0 0 3 1 -1\n", "optimal length"),
        ("0 tiny.map 4 3 0 0 3 1 nan\n", "optimal length"),
        ("0 tiny.map 4 3 0 0 3 1 abc\n", "optimal length"),
        ("version 1\nversion 1\n", "line 2: expected 9 columns"),
    ],
)
def test_movingai_scen_errors(tmp_path: Path, text: str, problem: str) -> None:
    path = tmp_path / "bad.scen"
    path.write_text(text)
    with pytest.raises(MapLoadError) as info:
        load_movingai_scen(path)
    assert str(path) in str(info.value)
    assert problem in str(info.value)


# ---------------------------------------------------------------------------------------------
# fuzz: bad input gives a result or MapLoadError, never anything else


def _result_or_maploaderror(fn, *args, **kwargs) -> None:
    try:
        fn(*args, **kwargs)
    except MapLoadError:
        pass


@given(st.binary(max_size=400))
@FUZZ
def test_fuzz_yaml_bytes(raw: bytes) -> None:
    _result_or_maploaderror(
        load_map_bytes, raw, pgm_bytes(np.zeros((2, 2), np.uint8)), image_name="f.pgm"
    )


_yaml_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**30), 10**30)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=10),
    lambda inner: st.lists(inner, max_size=4),
    max_leaves=8,
)
_yaml_keys = st.sampled_from(
    [
        "image",
        "resolution",
        "origin",
        "negate",
        "occupied_thresh",
        "free_thresh",
        "mode",
        "width",
        "height",
        "other",
    ]
)


@pytest.mark.slow
@given(st.dictionaries(_yaml_keys, _yaml_values, max_size=9))
@FUZZ
def test_fuzz_yaml_documents(doc: dict) -> None:
    raw = yaml.safe_dump(doc).encode()
    _result_or_maploaderror(
        load_map_bytes, raw, pgm_bytes(np.zeros((2, 3), np.uint8)), image_name="f.pgm"
    )


@given(st.binary(max_size=600))
@FUZZ
def test_fuzz_image_bytes(raw: bytes) -> None:
    _result_or_maploaderror(load_map_bytes, VALID_YAML, raw, image_name="f.img")


_SEED_IMAGES = [
    pgm_bytes(np.arange(48, dtype=np.uint8).reshape(6, 8) * 5),
    png_bytes(np.arange(48, dtype=np.uint8).reshape(6, 8) * 5),
    png_bytes(np.arange(96, dtype=np.uint8).reshape(4, 8, 3)),
    png_bytes(np.arange(128, dtype=np.uint8).reshape(4, 8, 4)),
]
_bmp = io.BytesIO()
Image.fromarray(np.arange(48, dtype=np.uint8).reshape(6, 8)).save(_bmp, format="BMP")
_SEED_IMAGES.append(_bmp.getvalue())


@given(
    seed=st.sampled_from(_SEED_IMAGES),
    edits=st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), max_size=6),
    cut=st.integers(0, 10_000),
    mode=st.sampled_from(["trinary", "scale", "raw"]),
    semantics=st.sampled_from(["ros1", "nav2"]),
)
@pytest.mark.slow
@FUZZ
def test_fuzz_mutated_images(seed: bytes, edits, cut: int, mode: str, semantics) -> None:
    raw = bytearray(seed)
    for pos, val in edits:
        raw[pos % len(raw)] = val
    raw = raw[: max(1, len(raw) - cut % 40)]
    _result_or_maploaderror(
        load_map_bytes,
        VALID_YAML + f"mode: {mode}\n".encode(),
        bytes(raw),
        image_name="m.img",
        semantics=semantics,
    )


_map_text = st.text(alphabet=st.sampled_from(list(".@GSOTWX\n\r\t 0123456789mapheightwidth")))


@given(st.one_of(st.text(max_size=200), _map_text.map(lambda t: t[:300])))
@FUZZ
def test_fuzz_movingai_map_text(text: str) -> None:
    _result_or_maploaderror(load_movingai_map_text, text)
    _result_or_maploaderror(load_movingai_map_text, "type octile\nheight 2\nwidth 2\nmap\n" + text)


_scen_text = st.text(alphabet=st.sampled_from(list("0123456789 \t\n.-eversionmapnaif")))


@given(st.one_of(st.text(max_size=200), _scen_text.map(lambda t: t[:300])))
@FUZZ
def test_fuzz_movingai_scen_text(text: str) -> None:
    _result_or_maploaderror(load_movingai_scen_text, text)
    _result_or_maploaderror(load_movingai_scen_text, "version 1\n0\ta.map\t4\t4\t" + text)


@given(st.binary(max_size=300))
@settings(max_examples=50, deadline=None)
def test_fuzz_movingai_files(raw: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.map"
        path.write_bytes(raw)
        _result_or_maploaderror(load_movingai_map, path)
        _result_or_maploaderror(load_movingai_scen, path)


# ---------------------------------------------------------------------------------------------
# real public maps (../shared/bench-data)


def _bench(*parts: str) -> Path:
    path = BENCH.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"bench data not available: {path}")
    return path


@pytest.mark.parametrize(
    ("rel", "size"),
    [
        ("turtlebot3_world/map.yaml", (384, 384)),
        ("turtlebot3_world/tb3_sandbox.yaml", (384, 384)),
        ("depot/depot.yaml", (604, 307)),
        ("lse_arena/lse_arena.yaml", (80, 60)),
    ],
)
@pytest.mark.parametrize("semantics", ["ros1", "nav2"])
def test_real_ros_maps(rel: str, size: tuple[int, int], semantics: str) -> None:
    loaded = load_map_yaml(_bench("rosmaps", *rel.split("/")), semantics=semantics)
    grid = loaded.grid
    assert (grid.width, grid.height) == size
    assert grid.resolution == 0.05
    assert np.any(grid.data == 0) and np.any(grid.data == 100)
    assert set(np.unique(grid.data)) <= {-1, 0, 100}
    if rel.startswith("depot"):
        assert codes(loaded) == ["unknown_as_free"]
        assert not np.any(grid.data == -1)  # all 205 grey loaded as free
    else:
        assert codes(loaded) == []
    if rel.startswith("turtlebot3_world"):
        assert grid.origin == (-10.0, -10.0, 0.0)
        assert np.count_nonzero(grid.data == -1) > grid.data.size // 2


@pytest.mark.parametrize(
    ("name", "size", "count"),
    [
        ("arena2", (281, 209), 910),
        ("lak304d", (193, 194), 773),
        ("random512-10-0", (512, 512), 1780),
    ],
)
def test_real_movingai(name: str, size: tuple[int, int], count: int) -> None:
    grid = load_movingai_map(_bench("movingai", f"{name}.map"))
    queries = load_movingai_scen(_bench("movingai", f"{name}.map.scen"))
    assert (grid.width, grid.height) == size
    assert len(queries) == count
    for q in queries:
        assert (q.width, q.height) == size
        for ix, iy in q.to_grid(grid.height):
            assert grid.data[iy, ix] == 0, (name, q)
    if name == "lak304d":
        assert any(q.start == q.goal and q.optimal_length == 0 for q in queries)


# ---------------------------------------------------------------------------------------------
# generated demo maps


def test_mapgen_is_deterministic() -> None:
    a, b = build_maps(), build_maps()
    assert set(a) == {
        "house",
        "u_trap",
        "wall_goal",
        "corridor",
        "dynamic_corridor",
        "narrow_gap",
        "house_door_closed",
        "clutter",
    }
    for name in a:
        np.testing.assert_array_equal(a[name].data, b[name].data)
        assert a[name].origin == b[name].origin
        assert set(np.unique(a[name].data)) == {-1, 0, 100}


def test_mapgen_sizes() -> None:
    maps = build_maps()
    house = maps["house"]
    assert house.resolution == 0.05
    assert (house.width, house.height) == (200, 160)
    assert house.geometry.size_m == pytest.approx((10.0, 8.0))
    assert maps["corridor"].geometry.size_m == pytest.approx((20.0, 2.4))
    assert maps["u_trap"].geometry.size_m == pytest.approx((8.0, 6.0))
    assert maps["wall_goal"].geometry.size_m == pytest.approx((6.0, 4.0))
    assert maps["dynamic_corridor"].geometry.size_m == pytest.approx((12.0, 3.2))
    # 0.25 m unknown band outside the walls, 0.15 m walls
    for grid in maps.values():
        assert np.all(grid.data[:5, :] == -1) and np.all(grid.data[:, -5:] == -1)
        assert np.all(grid.data[5:8, 8:-8] == 100)
        assert grid.data[8, grid.width // 2] in (0, 100)


def _reachable_with_clearance(grid: OccupancyGrid, clearance: float) -> np.ndarray:
    from scipy import ndimage

    free = grid.data == 0
    dist = ndimage.distance_transform_edt(free) * grid.resolution
    labels, _ = ndimage.label(dist > clearance, structure=np.ones((3, 3)))
    return labels


def test_mapgen_rooms_connected_for_inflated_robot() -> None:
    maps = build_maps()
    for name, (start, goal) in SUGGESTED_POSES.items():
        grid = maps[name]
        for x, y in (start, goal):
            ix, iy = grid.world_to_grid((x, y))
            assert grid.data[iy, ix] == 0, (name, x, y)
    house = maps["house"]
    labels = _reachable_with_clearance(house, 0.35)
    # room probes in world metres (the house spans -5..5 x -4..4)
    probes = {
        "kitchen": (-3.0, -0.5),
        "bedroom": (-2.0, 1.2),
        "living": (2.0, 0.5),
        "office": (0.5, -2.0),
        "bathroom": (3.3, -1.8),
    }
    ids = set()
    for room, xy in probes.items():
        ix, iy = house.world_to_grid(xy)
        assert labels[iy, ix] > 0, room
        ids.add(int(labels[iy, ix]))
    assert len(ids) == 1
    for name in ("u_trap", "corridor", "dynamic_corridor"):
        grid = maps[name]
        labels = _reachable_with_clearance(grid, 0.35)
        (sx, sy), (gx, gy) = SUGGESTED_POSES[name]
        s = labels[tuple(reversed(grid.world_to_grid((sx, sy))))]
        g = labels[tuple(reversed(grid.world_to_grid((gx, gy))))]
        assert s > 0 and s == g, name


def test_u_trap_opening_faces_start() -> None:
    grid = build_maps()["u_trap"]
    (sx, sy), (gx, gy) = SUGGESTED_POSES["u_trap"]
    xs = np.linspace(sx, gx, 200)
    hits = [
        x for x in xs if grid.data[grid.world_to_grid((x, sy))[1], grid.world_to_grid((x, sy))[0]]
    ]
    # the straight line from start to goal first meets the back of the U, not an arm
    assert hits and 4.9 < hits[0] < 5.3


def test_bundled_maps_match_generator() -> None:
    result = subprocess.run(
        [sys.executable, str(REPO_ROOT / "scripts" / "make_maps.py"), "--check"],
        capture_output=True,
        text=True,
        cwd=tempfile.gettempdir(),
        check=False,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    for name, grid in build_maps().items():
        loaded = load_map_yaml(REPO_ROOT / "maps" / f"{name}.yaml")
        np.testing.assert_array_equal(loaded.grid.data, grid.data)
        assert loaded.grid.origin == grid.origin
        assert "unknown_as_free" not in codes(loaded)
