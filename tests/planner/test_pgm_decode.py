"""The numpy decoder of binary 8-bit PGMs gives Pillow's values, and hands everything else on."""

from __future__ import annotations

import io

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from planner.world.maps.image import _decode_binary_pgm, _decode_image


def _pillow(data: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(data)) as im:
        return np.asarray(im, dtype=np.uint8)


@settings(max_examples=60, deadline=None)
@given(
    h=st.integers(1, 40),
    w=st.integers(1, 40),
    seed=st.integers(0, 2**32 - 1),
    comment=st.booleans(),
    crlf=st.booleans(),
)
def test_binary_pgm_equals_pillow(h: int, w: int, seed: int, comment: bool, crlf: bool) -> None:
    pixels = np.random.default_rng(seed).integers(0, 256, (h, w), dtype=np.uint8)
    sep = b"\r\n" if crlf else b"\n"
    head = b"P5" + sep + (b"# made by a test" + sep if comment else b"")
    data = head + f"{w} {h}".encode() + sep + b"255\n" + pixels.tobytes()
    fast = _decode_binary_pgm(data, 10**6)
    assert fast is not None and fast.shape == (h, w, 1)
    assert np.array_equal(fast[:, :, 0], _pillow(data))
    assert np.array_equal(fast[:, :, 0], pixels)


def test_pillow_written_pgm_takes_the_fast_path() -> None:
    pixels = np.arange(12, dtype=np.uint8).reshape(3, 4) * 20
    buf = io.BytesIO()
    Image.fromarray(pixels).save(buf, format="PPM")
    assert np.array_equal(_decode_binary_pgm(buf.getvalue(), 100)[:, :, 0], pixels)  # type: ignore[index]
    assert np.array_equal(_decode_image(io.BytesIO(buf.getvalue()), "m.pgm", 100)[:, :, 0], pixels)


def test_other_pgms_go_to_pillow() -> None:
    pixels = np.array([[0, 7], [3, 15]], np.uint8)
    ascii_pgm = b"P2\n2 2\n255\n0 7\n3 15\n"
    small_maxval = b"P5\n2 2\n15\n" + pixels.tobytes()
    short = b"P5\n2 2\n255\n" + pixels.tobytes()[:3]
    for data in (ascii_pgm, small_maxval, short, b"P5\n2 2\n255"):
        assert _decode_binary_pgm(data, 100) is None
    assert _decode_binary_pgm(b"P5\n2 2\n255\n" + pixels.tobytes(), 3) is None  # too many pixels
    out = _decode_image(io.BytesIO(ascii_pgm), "a.pgm", 100)
    assert np.array_equal(out[:, :, 0], _pillow(ascii_pgm))
