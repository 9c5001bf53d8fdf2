"""The image pyramid and the reference patches of the map search (SVO's feature alignment; docs/frontend.md,
Re-observation).

The search itself (affine warp of each reference patch from the relative pose, search level, template
warped from the stored reference tiles, inverse-compositional Gauss-Newton with affine brightness, the NCC
test, the retry from one level up) is compiled: previo/vision/map_search.h and patch_alignment.h, called as
previo._core.search_map_points by reproject.py. Here: the pyramid it searches (PyramidAtlas, by
cv2.pyrDown), and the entry points to the compiled reference tiles stored per map point and texture test
of a reference patch (previo/vision/reference_tiles.h); bilinear sampling for the sparse image alignment.
"""

from __future__ import annotations

from functools import cached_property

import cv2
import numpy as np

from previo._core import MAP_SEARCH_PATCH, MAP_SEARCH_TILE
from previo._core import patch_texture as _texture
from previo._core import reference_tiles as _tiles

PATCH = MAP_SEARCH_PATCH  # side of the aligned patch [px at the search level]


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
    """The TILE x TILE neighbourhood of each level-0 pixel px (K, 2) at every pyramid level (uint8 levels):
    (K, levels, TILE, TILE) float32, tile pixel (i, j) at level coordinates to_level(px) + (j, i) -
    (TILE - 1) / 2 (bilinear; samples beyond the image border repeat the border; vision/reference_tiles.h)."""
    return _tiles([np.ascontiguousarray(p) for p in pyramid], np.ascontiguousarray(px, np.float64).reshape(-1, 2))


def patch_texture(img: np.ndarray, px: np.ndarray) -> np.ndarray:
    """Texture of the level-0 patches of img (uint8) centred on px (K, 2), the test a reference patch must
    pass: RMS gradient [grey levels / px] along the weakest direction of the bordered 10 x 10 patch once
    gain and offset are taken out (the template test of the search, previo/vision/patch_alignment.h)."""
    return _texture(np.ascontiguousarray(img), np.ascontiguousarray(px, np.float64).reshape(-1, 2))
