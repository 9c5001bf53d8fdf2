"""The image pyramid and the reference patches of the map search (SVO's feature alignment; docs/frontend.md,
Re-observation).

The search itself (affine warp of each reference patch from the relative pose, search level, template
warped from the stored reference tiles, inverse-compositional Gauss-Newton with affine brightness, the NCC
test, the retry from one level up) is compiled: previo/vision/map_search.h and patch_alignment.h, called as
previo._core.search_map_points by reproject.py. Here: the pyramid it searches (PyramidAtlas, by
cv2.pyrDown), the reference tiles stored per map point, and the texture test of a reference patch.
"""

from __future__ import annotations

from functools import cached_property

import cv2
import numpy as np

from previo._core import MAP_SEARCH_PATCH, MAP_SEARCH_TILE
from previo._core import patch_texture as _texture

PATCH = MAP_SEARCH_PATCH  # side of the aligned patch [px at the search level]
_S = PATCH + 2  # with a one-pixel border for the template gradient
_OFF = np.arange(_S, dtype=np.float64) - 0.5 * (_S - 1)  # sample offsets, centred on the point
_GRID = np.meshgrid(_OFF, _OFF)  # template offsets (x, y), (S, S) each


class PyramidAtlas:
    """An image pyramid (levels + 1 images by cv2.pyrDown; `levels()`, what the map search reads) and, built
    when first asked for (by the sparse image alignment), the atlas: the levels side by side in one image of
    the input's type, level l in columns x0[l] .. x0[l] + width_l - 1 and rows 0 .. height_l - 1
    (shape[l] = height_l, width_l)."""

    def __init__(self, img: np.ndarray, levels: int):
        self._pyr = [img]
        for _ in range(levels):
            self._pyr.append(cv2.pyrDown(self._pyr[-1]))

    def levels(self) -> list[np.ndarray]:
        return self._pyr

    @cached_property
    def shape(self) -> np.ndarray:
        return np.array([p.shape for p in self._pyr])  # (levels + 1, 2): height, width

    @cached_property
    def x0(self) -> np.ndarray:
        return np.cumsum([0] + [p.shape[1] for p in self._pyr[:-1]])

    @cached_property
    def image(self) -> np.ndarray:
        pyr = self._pyr
        out = np.zeros((pyr[0].shape[0], int(self.x0[-1] + pyr[-1].shape[1])), pyr[0].dtype)
        for x0, p in zip(self.x0, pyr):
            out[: p.shape[0], x0:x0 + p.shape[1]] = p
        return out


def to_level(px: np.ndarray, level) -> np.ndarray:
    """Level-0 pixel coordinates -> coordinates in pyramid level `level` (pyrDown halves about pixel centres)."""
    s = np.exp2(-np.asarray(level, float))
    return (px + 0.5) * (s[..., None] if np.ndim(s) else s) - 0.5


TILE = MAP_SEARCH_TILE  # side of the stored reference patch per pyramid level (templates are sampled inside it)
_TC = 0.5 * (TILE - 1)


def bilinear(stack: np.ndarray, k: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear samples of images stack[k] (stack (M, h, w)) at x, y (K, ...), k (K,); and a mask of the
    rows whose samples all lie inside their image."""
    h, w = stack.shape[1:]
    inside = ((x >= 0) & (y >= 0) & (x <= w - 1) & (y <= h - 1)).reshape(len(k), -1).all(axis=1)
    x = np.minimum(np.maximum(x, 0), w - 1.001)
    y = np.minimum(np.maximum(y, 0), h - 1.001)
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = x - x0, y - y0
    i = (np.asarray(k, np.int64).reshape((-1,) + (1,) * (x.ndim - 1)) * h + y0) * w + x0  # flat index
    flat = np.ascontiguousarray(stack).reshape(-1)
    v00, v01, v10, v11 = flat[i], flat[i + 1], flat[i + w], flat[i + w + 1]
    return (v00 * (1 - fx) + v01 * fx) * (1 - fy) + (v10 * (1 - fx) + v11 * fx) * fy, inside


def reference_tiles(pyramid: list, px: np.ndarray) -> np.ndarray:
    """The TILE x TILE neighbourhood of each level-0 pixel px (K, 2) at every pyramid level: (K, levels,
    TILE, TILE) float32, tile pixel (i, j) at level coordinates to_level(px) + (j, i) - (TILE - 1) / 2
    (samples beyond the image border repeat the border)."""
    g = np.arange(TILE) - _TC
    out = np.empty((len(px), len(pyramid), TILE, TILE), np.float32)
    for lvl, img in enumerate(pyramid):
        c = to_level(np.asarray(px, float), lvl)
        x = np.broadcast_to(c[:, 0, None, None] + g[None, None, :], (len(px), TILE, TILE))
        y = np.broadcast_to(c[:, 1, None, None] + g[None, :, None], (len(px), TILE, TILE))
        out[:, lvl] = bilinear(np.asarray(img)[None], np.zeros(len(px), np.int64), x, y)[0]
    return out


def patch_texture(img: np.ndarray, px: np.ndarray) -> np.ndarray:
    """Texture of the level-0 patches of img centred on px (K, 2), the test a reference patch must pass: RMS
    gradient [grey levels / px] along the weakest direction once gain and offset are taken out (the
    template test of the search, previo/vision/patch_alignment.h)."""
    ox, oy = _GRID
    P = bilinear(np.asarray(img)[None], np.zeros(len(px), np.int64), px[:, 0, None, None] + ox, px[:, 1, None, None] + oy)[0]
    return _texture(np.ascontiguousarray(P, dtype=np.float64))
