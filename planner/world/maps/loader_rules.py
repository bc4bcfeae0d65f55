"""Pixel -> occupancy exactly as the real map loaders compute it, one rule set per loader.

Read from the loaders' sources (behaviour restated here, no code copied):

``ros1``: ROS 1 ``map_server`` (navigation noetic-devel, 1.17, ``image_loader.cpp``; SDL_image
    decodes the file):

    * the mean of the channels (all of them in trinary mode or without an alpha mask; the
      colour channels in scale/raw mode of an RGBA image), double precision;
    * ``alpha`` is the *last* channel of any multi-channel image (the blue channel of an RGB
      image), 1 for a greyscale image;
    * ``negate`` flips the mean (``255 - mean``) in every mode, raw included;
    * raw: the mean truncated to ``unsigned char`` and stored as ``int8`` (so 101..127 stay,
      128..255 wrap to -128..-1);
    * ``occ = (255 - mean) / 255``: ``occ > occupied_thresh`` -> 100, ``occ < free_thresh``
      -> 0, else trinary (or scale with ``alpha == 0``) -> -1, else scale ->
      ``trunc(1 + 98 * r)``, ``r = (occ - free) / (occupied - free)``.

``nav2-humble``: Nav2 Humble (``nav2_map_server`` 1.1, ``map_io.cpp``; GraphicsMagick Q16
    decodes, quantum = 257 x the 8-bit value):

    * the mean of R, G, B quanta (plus ``MaxRGB - opacity``, i.e. alpha, in trinary mode of
      an image with alpha), ``shade = mean / 65535``, ``occ = shade`` if negate else
      ``1 - shade`` (double);
    * trinary: ``occupied < occ`` -> 100, ``occ < free`` -> 0, else -1 (strict, double);
    * scale: a pixel that is not opaque -> -1, then the same strict tests, between them
      ``rint(r * 100)`` (round half to even);
    * raw: ``round(shade * 255)`` (negate ignored), kept if 0..100, else -1.

``nav2-jazzy``: Nav2 Jazzy from 1.3.7, also Kilted and Rolling (the Eigen rewrite of
    ``loadMapFromFile``):

    * the image converted to 8-bit grey by GraphicsMagick (Rec. 601 luma in Q16 integer
      arithmetic, ``(306 R + 601 G + 117 B) >> 10``, then ``/ 257``; a grey pixel keeps its
      value), ``occ = g / 255`` (negate) or ``1 - g / 255``, in single precision;
    * ``occ >= occupied`` -> 100, ``occ <= free`` -> 0 (inclusive; the thresholds rounded to
      float), else -1; scale: between them ``round(((occ - free) / (occupied - free)) * 100)``
      in float (half away from zero);
    * trinary and scale: any pixel with alpha < 255 -> -1;
    * raw: the grey value as ``int8``, kept if 0..100, else -1 (negate ignored).

Every rule works on a lookup table over the possible channel sums (or grey values), so the
per-pixel cost is one table lookup.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

Semantics = Literal["ros1", "nav2-humble", "nav2-jazzy"]
#: The loaders this module reproduces, in the order the README lists them.
SEMANTICS: tuple[str, ...] = ("ros1", "nav2-humble", "nav2-jazzy")
#: Older spellings accepted on input.
SEMANTICS_ALIASES: dict[str, str] = {"nav2": "nav2-jazzy", "noetic": "ros1"}
DEFAULT_SEMANTICS: Semantics = "nav2-jazzy"

_Q16 = 257  # GraphicsMagick Q16: quantum = 257 * 8-bit value
_MAXRGB = 65535.0


def resolve_semantics(name: object) -> Semantics:
    """A semantics name (or alias) -> its canonical name; ValueError names the choices."""
    key = str(name).strip().lower() if isinstance(name, str) else name
    key = SEMANTICS_ALIASES.get(key, key) if isinstance(key, str) else key
    if key not in SEMANTICS:
        raise ValueError(
            f"map semantics must be one of {', '.join(SEMANTICS)} (or nav2 = nav2-jazzy), "
            f"got {name!r}"
        )
    return key  # type: ignore[return-value]


def _ros1(
    pixels: NDArray[np.uint8], mode: str, negate: bool, occ_th: float, free_th: float
) -> NDArray[np.int8]:
    n = pixels.shape[2]
    n_avg = n if (mode == "trinary" or n != 4) else n - 1
    sums = pixels[:, :, :n_avg].sum(axis=2, dtype=np.uint16)
    avg = np.arange(255 * n_avg + 1, dtype=np.float64) / float(n_avg)
    if negate:
        avg = 255.0 - avg
    if mode == "raw":
        lut = np.trunc(avg).astype(np.uint8).view(np.int8)
        out: NDArray[np.int8] = lut[sums]
        return out
    occ = (255.0 - avg) / 255.0
    occupied = occ > occ_th
    free = occ < free_th
    lut = np.where(occupied, 100, np.where(free, 0, -1)).astype(np.int8)
    if mode == "trinary":
        out = lut[sums]
        return out
    ratio = (occ - free_th) / (occ_th - free_th)
    scaled = np.trunc(1.0 + 98.0 * ratio)
    mid = ~occupied & ~free
    out = np.where(mid, np.clip(scaled, 0, 100), lut).astype(np.int8)[sums]
    if n > 1:  # alpha: the last channel (blue of an RGB image); 0 -> unknown between
        out[mid[sums] & (pixels[:, :, n - 1] == 0)] = -1
    return out


def _humble(
    pixels: NDArray[np.uint8], mode: str, negate: bool, occ_th: float, free_th: float
) -> NDArray[np.int8]:
    n = pixels.shape[2]
    has_alpha = n == 4
    if n == 1:
        sums = pixels[:, :, 0].astype(np.uint16) * 3
        k = 3
    elif mode == "trinary" and has_alpha:
        sums = pixels.sum(axis=2, dtype=np.uint16)
        k = 4
    else:
        sums = pixels[:, :, :3].sum(axis=2, dtype=np.uint16)
        k = 3
    total = np.arange(255 * k + 1, dtype=np.float64) * _Q16
    shade = (total / float(k)) / _MAXRGB
    if mode == "raw":
        pct = np.floor(shade * 255.0 + 0.5)  # std::round of a non-negative value
        lut = np.where((pct >= 0) & (pct <= 100), pct, -1).astype(np.int8)
        out: NDArray[np.int8] = lut[sums]
        return out
    occ = shade if negate else 1.0 - shade
    occupied = occ_th < occ
    free = occ < free_th
    lut = np.where(occupied, 100, np.where(free, 0, -1)).astype(np.int8)
    if mode == "scale":
        mid = ~occupied & ~free
        scaled = np.rint((occ - free_th) / (occ_th - free_th) * 100.0)
        lut = np.where(mid, scaled, lut).astype(np.int8)
    out = lut[sums]
    if mode == "scale" and has_alpha:
        out[pixels[:, :, 3] != 255] = -1
    return out


def _jazzy_grey(pixels: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """GraphicsMagick's 8-bit grey of each pixel (Rec. 601 luma in Q16 integer arithmetic)."""
    if pixels.shape[2] == 1:
        return np.ascontiguousarray(pixels[:, :, 0])
    rgb = pixels[:, :, :3].astype(np.uint32) * _Q16
    q = (rgb[:, :, 0] * 306 + rgb[:, :, 1] * 601 + rgb[:, :, 2] * 117) >> 10
    grey: NDArray[np.uint8] = (q // _Q16).astype(np.uint8)
    return grey


def _jazzy(
    pixels: NDArray[np.uint8], mode: str, negate: bool, occ_th: float, free_th: float
) -> NDArray[np.int8]:
    grey = _jazzy_grey(pixels)
    levels = np.arange(256)
    if mode == "raw":
        lut = np.where(levels <= 100, levels, -1).astype(np.int8)
        out: NDArray[np.int8] = lut[grey]
        return out
    f32 = np.float32
    norm = levels.astype(f32) / f32(255.0)
    if not negate:
        norm = f32(1.0) - norm
    occ_f, free_f = f32(occ_th), f32(free_th)
    occupied = norm >= occ_f
    free = norm <= free_f
    lut = np.full(256, -1, dtype=np.int8)
    lut[occupied] = 100
    lut[free] = 0
    if mode == "scale":
        mid = (norm > free_f) & (norm < occ_f)
        scaled = ((norm - free_f) / f32(occ_th - free_th)) * f32(100.0)
        rounded = np.where(scaled >= 0, np.floor(scaled + f32(0.5)), np.ceil(scaled - f32(0.5)))
        lut = np.where(mid, rounded, lut).astype(np.int8)
    out = lut[grey]
    if pixels.shape[2] == 4:
        out[pixels[:, :, 3] < 255] = -1
    return out


def pixels_to_occupancy(
    pixels: NDArray[np.uint8],
    *,
    mode: str,
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
    semantics: Semantics,
) -> NDArray[np.int8]:
    """(H, W, C) uint8 pixels (C = 1 grey, 3 RGB, 4 RGBA; image row 0 first) -> (H, W) int8
    occupancy (still image row 0 first), as the loader ``semantics`` computes it.

    Example::

        px = np.array([[[0], [128], [254]]], dtype=np.uint8)
        pixels_to_occupancy(px, mode="trinary", negate=False, occupied_thresh=0.65,
                            free_thresh=0.196, semantics="ros1").tolist()   # [[100, -1, 0]]
    """
    rule = {"ros1": _ros1, "nav2-humble": _humble, "nav2-jazzy": _jazzy}[
        resolve_semantics(semantics)
    ]
    return rule(pixels, mode, bool(negate), float(occupied_thresh), float(free_thresh))
