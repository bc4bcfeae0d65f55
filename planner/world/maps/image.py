"""Map images (PGM, PNG, BMP) decoded to 8-bit pixel arrays, size-checked from the header."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import IO

import numpy as np
from numpy.typing import NDArray

from planner.errors import MapLoadError
from planner.world.maps.diagnostics import _fail

DEFAULT_MAX_PIXELS = 50_000_000
#: An image file larger than this is refused before decoding (a 50 Mpx RGBA BMP is 200 MB).
MAX_IMAGE_BYTES = 256 << 20
#: Pillow format names accepted for map images (PPM covers PGM and PBM).
IMAGE_FORMATS: tuple[str, ...] = ("PNG", "PPM", "BMP")
_IMAGE_MODES = frozenset({"L", "LA", "P", "RGB", "RGBA", "1"})


@contextmanager
def _quiet_pil() -> Iterator[None]:
    """Silence Pillow's warnings (DecompressionBombWarning, palette notes) while decoding."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


_PGM_SPACE = frozenset(b" \t\n\r\v\f")


def _decode_binary_pgm(data: bytes, max_pixels: int) -> NDArray[np.uint8] | None:
    """A binary 8-bit PGM (``P5``, maxval 255) decoded with numpy -> (H, W, 1) uint8, or None.

    The format (netpbm's pgm(5)): ``P5``, then width, height and maxval as ASCII decimals
    separated by whitespace (``#`` comments to the end of a line allowed between them), one
    whitespace byte, then ``width * height`` bytes, row 0 first. These are the values Pillow
    decodes (tested). Anything else (ASCII ``P2``, maxval other than 255, short data, a
    header this reader does not take, more pixels than ``max_pixels``) returns None and goes
    to Pillow, which also words the errors. Saves importing Pillow for the bundled maps.
    """
    if data[:2] != b"P5":
        return None
    pos, n = 2, len(data)
    fields: list[int] = []
    while len(fields) < 3:
        start = pos
        while pos < n and (data[pos] in _PGM_SPACE or data[pos] == 35):  # 35: '#'
            if data[pos] == 35:
                end = data.find(b"\n", pos)
                if end < 0:
                    return None
                pos = end
            pos += 1
        if pos == start:
            return None  # fields must be separated
        start = pos
        while pos < n and 48 <= data[pos] <= 57:  # ASCII digits
            pos += 1
        if pos == start or pos - start > 9:
            return None
        fields.append(int(data[start:pos]))
    width, height, maxval = fields
    if pos >= n or data[pos] not in _PGM_SPACE or maxval != 255:
        return None
    pos += 1
    if width <= 0 or height <= 0 or width * height > max_pixels:
        return None
    if n - pos < width * height:
        return None
    pixels = np.frombuffer(data, dtype=np.uint8, count=width * height, offset=pos)
    return pixels.reshape(height, width, 1).copy()


def _decode_image(fp: IO[bytes], name: str, max_pixels: int) -> NDArray[np.uint8]:
    """Decode an 8-bit image (the one image decoder) -> (H, W, C) uint8, C in {1, 3, 4}.

    C == 1 is greyscale, 3 is RGB, 4 is RGBA (LA is widened to RGBA, P and 1 are converted).
    The pixel count is checked against ``max_pixels`` from the header, before decoding.
    A binary 8-bit PGM is decoded with numpy (:func:`_decode_binary_pgm`); the rest with
    Pillow.
    """
    start = fp.tell()
    if fp.read(2) == b"P5":
        fp.seek(start)
        fast = _decode_binary_pgm(fp.read(), max_pixels)
        if fast is not None:
            return fast
    fp.seek(start)
    from PIL import Image, UnidentifiedImageError  # only when a map image is decoded

    with _quiet_pil():
        try:
            im = Image.open(fp, formats=IMAGE_FORMATS)
        except UnidentifiedImageError as exc:
            raise _fail(name, "not a readable PGM, PNG or BMP image") from exc
        except Image.DecompressionBombError as exc:
            raise _fail(name, f"image has too many pixels: {exc}") from exc
        except Exception as exc:
            raise _fail(name, f"cannot read image header: {exc}") from exc
        try:
            width, height = im.size
            if width <= 0 or height <= 0:
                raise _fail(name, f"image has no pixels ({width}x{height})")
            if width * height > max_pixels:
                raise _fail(
                    name,
                    f"image is {width}x{height} = {width * height} pixels, more than "
                    f"max_pixels={max_pixels}",
                )
            if im.mode not in _IMAGE_MODES:
                raise _fail(
                    name,
                    f"unsupported image mode {im.mode!r} (16-bit, float and CMYK images are "
                    "not supported; use 8-bit greyscale, RGB or RGBA)",
                )
            try:
                im.load()
                if im.mode == "1":
                    conv: Image.Image = im.convert("L")
                elif im.mode == "P":
                    conv = im.convert("RGBA" if "transparency" in im.info else "RGB")
                elif im.mode == "LA":
                    conv = im.convert("RGBA")
                else:
                    conv = im
                arr = np.asarray(conv, dtype=np.uint8)
            except MapLoadError:
                raise
            except Exception as exc:  # truncated data, bad chunks, decoder errors
                raise _fail(name, f"truncated or corrupt image: {exc}") from exc
        finally:
            im.close()
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[2] not in (1, 3, 4) or arr.shape[:2] != (height, width):
        raise _fail(name, f"unexpected decoded image shape {arr.shape}")
    return arr
