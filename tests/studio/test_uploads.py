"""Hostile uploads (issue 16: 1, 6, 11, 24 and an adversarial pass): every bad file is one
short notification naming the problem, changes nothing, leaves nothing on disk and never
shows a server path."""

from __future__ import annotations

import io
import struct
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from studio import files as F
from studio.app import Studio


def make_zip(files: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    return buf.getvalue()


BOMB = "\n".join(
    ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    + [
        f"{n}: &{n} [{', '.join(['*' + p] * 9)}]"
        for p, n in zip("abcdefgh", "bcdefghi", strict=True)
    ]
)
MAP_YAML = b"image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"


def pgm(pixels: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(pixels.astype(np.uint8)).save(buf, format="PPM")
    return buf.getvalue()


ROOM = np.full((60, 60), 254, np.uint8)
ROOM[0, :] = ROOM[-1, :] = ROOM[:, 0] = ROOM[:, -1] = 0


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Studio:
    st = Studio(port=0, export_dir=tmp_path_factory.mktemp("exports"), max_upload_bytes=2_000_000)
    st.start()
    yield st
    st.stop()


def uploads_on_disk(st: Studio) -> list[Path]:
    return sorted(st._core.temp_dir().glob("upload-*"))


def refused(st: Studio, name: str, content: bytes, *want: str, title: str = "Map not loaded"):
    """Upload ``content``; it must be refused with one line containing every ``want``."""
    before = (st.scenario, uploads_on_disk(st))
    n = len(st.messages)
    t0 = time.process_time()  # CPU seconds of this process: an expansion would burn them
    assert st.upload_map(name, content) is False
    assert time.process_time() - t0 < 3.0, name
    assert len(st.messages) > n, name
    msg = st.messages[-1]
    assert title in msg, (name, msg)
    for w in want:
        assert w in msg, (name, w, msg)
    assert "\n" not in msg and len(msg) < 600, msg
    assert str(st._core.temp_dir()) not in msg and "/tmp/" not in msg, msg
    assert (st.scenario, uploads_on_disk(st)) == before, name
    return msg


def test_alias_bomb_and_deep_yaml_uploads(studio: Studio) -> None:
    refused(studio, "bomb.yaml", BOMB.encode(), "bomb.yaml", "billion laughs")
    refused(studio, "bomb.zip", make_zip({"bomb.yaml": BOMB.encode(), "m.pgm": pgm(ROOM)}),
            "billion laughs")  # fmt: skip
    refused(studio, "deep.yaml", b"[" * 50_000, "nested deeper than 64 levels")
    refused(studio, "deep.zip", make_zip({"m.yaml": b"{a: " * 5000, "m.pgm": pgm(ROOM)}),
            "nested deeper")  # fmt: skip


def test_import_parameters_bomb_and_garbage(studio: Studio) -> None:
    for content, want in (
        (BOMB.encode() + b"\napf_local: {att_gain: *i}\n", "billion laughs"),
        (b"[" * 50_000, "nested deeper"),
        (b"apf_local:\n  att_gain: 1.0\n  att_gain: 2.0\n", "duplicate key 'att_gain' at line 3"),
        (b"\x00\xff\xfe" * 50, "not valid YAML"),
        (b"apf_local: {stuck_speed: 0.4}\n", "must be below apf_local.max_speed"),
    ):
        n = len(studio.messages)
        t0 = time.process_time()
        assert studio.import_params("p.yaml", content) is None
        assert time.process_time() - t0 < 3.0
        assert len(studio.messages) > n
        msg = studio.messages[-1]
        assert "Parameters not imported" in msg and want in msg, msg
        assert "\n" not in msg and len(msg) < 600


def test_huge_png_is_refused_from_its_header(studio: Studio) -> None:
    buf = io.BytesIO()
    Image.new("L", (5000, 5000), 254).save(buf, format="PNG", optimize=True)
    small = buf.getvalue()
    assert len(small) < 200_000  # a small file that decodes to 25 Mpx
    msg = refused(studio, "big.zip", make_zip({"m.yaml": MAP_YAML.replace(b"pgm", b"png"),
                  "m.png": small}), "5000x5000", "max_pixels=4000000")  # fmt: skip
    assert "m.png" in msg


def test_zip_tricks(studio: Studio) -> None:
    # a declared size far over the cap (the central directory lies)
    data = bytearray(make_zip({"m.yaml": MAP_YAML, "m.pgm": pgm(ROOM)}))
    cd = data.index(b"PK\x01\x02")
    data[cd + 24 : cd + 28] = struct.pack("<I", 0xFFFFFFF0)
    refused(studio, "huge.zip", bytes(data), "unpacks to")
    # thousands of members
    many = {f"f{i}.txt": b"" for i in range(500)}
    refused(
        studio, "many.zip", make_zip({**many, "m.yaml": MAP_YAML}), "501 files", "more than 100"
    )
    # no YAML, two YAMLs, the named image missing
    refused(studio, "none.zip", make_zip({"m.pgm": pgm(ROOM)}), "no map YAML")
    refused(studio, "two.zip", make_zip({"a.yaml": MAP_YAML, "b.yaml": MAP_YAML}), "several")
    refused(studio, "miss.zip", make_zip({"m.yaml": MAP_YAML, "x.pgm": pgm(ROOM)}),
            "names image 'm.pgm', which is not in the archive")  # fmt: skip
    # a corrupt member (bad CRC) and garbage posing as a zip
    bad = bytearray(make_zip({"m.yaml": MAP_YAML, "m.pgm": pgm(ROOM)}))
    i = bad.index(b"P6" if b"P6" in bad else b"m.pgm") + 40
    bad[i : i + 8] = b"\xff" * 8
    refused(studio, "crc.zip", bytes(bad), "crc.zip")
    refused(studio, "fake.zip", b"PK\x03\x04" + b"\x00" * 100, "not a valid zip")


def test_zip_with_parent_paths_stays_inside(studio: Studio, tmp_path: Path) -> None:
    data = make_zip({"../../../evil/m.yaml": MAP_YAML, "../../../evil/m.pgm": pgm(ROOM)})
    assert studio.upload_map("dots.zip", data) is True, studio.messages[-1]
    saved = studio.scenario.map_path
    assert saved.parent.parent == studio._core.temp_dir()
    assert sorted(p.name for p in saved.parent.iterdir()) == ["m.pgm", "m.yaml"]
    assert not (studio._core.temp_dir().parent / "evil").exists()
    assert studio.scenario.map.grid.source == "m.yaml + m.pgm"


def test_wrong_kinds_empty_and_garbage(studio: Studio) -> None:
    scen = b"map: ../house.yaml\nstart: [0, 0]\ngoal: [1, 1]\n"
    refused(studio, "scenario.yaml", scen, "this is a scenario YAML", "not a map YAML")
    refused(studio, "s.zip", make_zip({"s.yaml": scen, "m.pgm": pgm(ROOM)}), "scenario YAML")
    refused(studio, "empty.yaml", b"", "empty.yaml", "mapping")
    refused(studio, "garbage.yaml", bytes(range(256)) * 4, "not valid YAML")
    refused(studio, "list.yaml", b"- 1\n- 2\n", "mapping")
    refused(studio, "e.zip", make_zip({"m.yaml": MAP_YAML, "m.pgm": b""}), "m.pgm")
    refused(studio, "g.zip", make_zip({"m.yaml": MAP_YAML, "m.pgm": b"\x89PNG" + b"\x00" * 64}),
            "m.pgm")  # fmt: skip
    refused(studio, "dup.yaml", MAP_YAML + b"image: other.pgm\n", "duplicate key 'image' at line 4",
            "map_server would silently keep the last")  # fmt: skip


@pytest.mark.parametrize(
    ("line", "want"),
    [
        (b"resolution: abc", "'resolution' must be a number"),
        (b"resolution: .nan", "'resolution' must be a positive number"),
        (b"resolution: 1.0e308", "'resolution'"),
        (b"resolution: 1e-300", "'resolution'"),
        (b"origin: [1.0e308, 0.0, 0.0]", "'origin'"),
        (b"origin: [ten, 0.0]", "'origin'"),
    ],
)
def test_invalid_numbers_in_map_yaml(studio: Studio, line: bytes, want: str) -> None:
    key = line.split(b":")[0]
    text = b"\n".join(ln for ln in MAP_YAML.splitlines() if not ln.startswith(key)) + b"\n" + line
    refused(studio, "n.yaml", text, want)


def test_failed_upload_names_the_upload_and_leaves_no_folder(studio: Studio) -> None:
    unknown = np.full((40, 40), 205, np.uint8)
    msg = refused(studio, "dark.zip", make_zip({"m.yaml": MAP_YAML, "m.pgm": pgm(unknown)}),
                  "m.yaml + m.pgm", "no free space", "every cell is unknown")  # fmt: skip
    assert "upload-" not in msg


def test_yaml_then_image_upload(studio: Studio) -> None:
    assert studio.upload_map("m.yaml", MAP_YAML) is False
    assert "Map YAML received" in studio.messages[-1] and "(m.pgm)" in studio.messages[-1]
    assert studio.upload_map("room.pgm", pgm(ROOM)) is True, studio.messages[-1]
    img = studio.scenario.map_path.parent / "room.pgm"
    assert img.is_file() and studio.scenario.map.meta["image"] == "room.pgm"
    assert "image: room.pgm" in studio.scenario.map_path.read_text()


def test_upload_reads_the_map_with_the_chosen_loader_semantics(studio: Studio) -> None:
    """Raw mode, value 120: ROS 1's map_server keeps it (101..127 stay), Nav2 makes it
    unknown; the Files tab's "map semantics" choice decides, and the export says which."""
    raw = np.where(ROOM == 0, 100, 0).astype(np.uint8)  # raw mode: the values themselves
    raw[20:30, 20:30] = 120
    yaml_raw = MAP_YAML.replace(b"m.pgm", b"raw.pgm") + b"mode: raw\n"
    content = make_zip({"m.yaml": yaml_raw, "raw.pgm": pgm(raw)})
    assert studio.upload_map("raw.zip", content, map_semantics="ros1") is True, studio.messages[-1]
    grid = studio.scenario.map.grid.data
    assert (grid == 120).sum() == 100 and studio.scenario.map.meta["semantics"] == "ros1"
    assert "map_semantics: ros1" in studio.export_scenario()[1].decode()
    assert studio.upload_map("raw.zip", content, map_semantics="nav2-humble") is True
    grid = studio.scenario.map.grid.data
    assert (grid == 120).sum() == 0 and (grid[30:40, 20:30] == -1).all()  # row 0 at the origin
    assert studio.panels is not None
    assert set(studio.panels.map_semantics.options) == {"ros1", "nav2-humble", "nav2-jazzy"}
    assert studio.panels.map_semantics.value == "nav2-jazzy"  # the default


def test_image_key_and_split_zip_on_bad_yaml() -> None:
    assert F.image_key(b"[" * 1000) is None  # no RecursionError
    assert F.image_key(BOMB.encode()) is None
    assert F.image_key(b"resolution: 1\n") is None
    with pytest.raises(F.UploadError, match="not valid YAML"):
        F.split_zip("a.zip", make_zip({"a.yaml": b"image: [", "a.pgm": b""}), 10_000)
