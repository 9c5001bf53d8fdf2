"""Feature alignment of reference patches in a new image (SVO's feature alignment; docs/frontend.md,
Re-observation).

For each point: the affine warp A = d px_cur / d px_ref of the patch between its reference keyframe and the
current camera, from the relative pose under the fronto-parallel approximation (the patch's pixels lie on
the plane through the point parallel to the reference image plane); the search level of the current
pyramid where the warped patch is not magnified (det A <= 3, as SVO); the reference patch warped by A^-1
into that level (sampled from the point's stored reference tiles, one per pyramid level); then
inverse-compositional Gauss-Newton alignment of the 2D position with an affine brightness model (gain and
offset) at that level (reproject.py retries a failure from one level up). Accepted by the zero-mean NCC of
the aligned patch.
All batched over the points; any point whose patch would leave an image, or has no texture, is rejected
(a flag), never an exception.
"""

from __future__ import annotations

import cv2
import numpy as np

PATCH = 8  # side of the aligned patch [px at the search level]
_S = PATCH + 2  # with a one-pixel border for the template gradient
_OFF = np.arange(_S, dtype=np.float64) - 0.5 * (_S - 1)  # sample offsets, centred on the point
_GRID = np.meshgrid(_OFF, _OFF)  # template offsets (x, y), (S, S) each


class PyramidAtlas:
    """An image pyramid (levels + 1 images by cv2.pyrDown) with its levels side by side in one image of
    the input's type, so that patches at different levels are aligned in one batch: level l occupies
    columns x0[l] .. x0[l] + width_l - 1 and rows 0 .. height_l - 1."""

    def __init__(self, img: np.ndarray, levels: int):
        pyr = [img]
        for _ in range(levels):
            pyr.append(cv2.pyrDown(pyr[-1]))
        h = pyr[0].shape[0]
        self.x0 = np.cumsum([0] + [p.shape[1] for p in pyr[:-1]])
        self.shape = np.array([p.shape for p in pyr])  # (levels + 1, 2): height, width
        self.image = np.zeros((h, int(self.x0[-1] + pyr[-1].shape[1])), img.dtype)
        for x0, p in zip(self.x0, pyr):
            self.image[: p.shape[0], x0:x0 + p.shape[1]] = p

    def levels(self) -> list[np.ndarray]:
        return [self.image[:h, x0:x0 + w] for x0, (h, w) in zip(self.x0, self.shape)]

    def to_atlas(self, px: np.ndarray, level: np.ndarray) -> np.ndarray:
        """Level-0 pixels (K, 2) -> atlas coordinates at each point's level."""
        return to_level(px, level) + np.c_[self.x0[level], np.zeros(len(level))]

    def from_atlas(self, u: np.ndarray, level: np.ndarray) -> np.ndarray:
        return from_level(u - np.c_[self.x0[level], np.zeros(len(level))], level)

    def bounds(self, level: np.ndarray) -> np.ndarray:
        """(K, 4) x_min, x_max, y_min, y_max in atlas coordinates of each point's level."""
        x0 = self.x0[level]
        return np.stack((x0, x0 + self.shape[level, 1] - 1, np.zeros(len(level)), self.shape[level, 0] - 1), axis=1)


def to_level(px: np.ndarray, level) -> np.ndarray:
    """Level-0 pixel coordinates -> coordinates in pyramid level `level` (pyrDown halves about pixel centres)."""
    s = np.exp2(-np.asarray(level, float))
    return (px + 0.5) * (s[..., None] if np.ndim(s) else s) - 0.5


def from_level(px: np.ndarray, level) -> np.ndarray:
    s = np.exp2(np.asarray(level, float))
    return (px + 0.5) * (s[..., None] if np.ndim(s) else s) - 0.5


def affine_warps(cam, R_ref: np.ndarray, p_ref: np.ndarray, ref_px: np.ndarray, z_ref: np.ndarray,
                 R_cur: np.ndarray, p_cur: np.ndarray, step: float = 4.0) -> np.ndarray:
    """A (K, 2, 2) = d px_cur / d px_ref (level-0 pixels) by finite differences of `step` px: the
    neighbours of each reference pixel back-projected to the point's reference depth z_ref (fronto-parallel
    plane), moved to the current camera (R_ref / R_cur: (K, 3, 3) or (3, 3) camera attitudes, p: centres)
    and projected. Rows where a neighbour falls behind the current camera are NaN."""
    K = len(ref_px)
    pts = np.concatenate((ref_px, ref_px + (step, 0.0), ref_px + (0.0, step)))
    xn = cam.pixel_to_normalized(pts)
    Xr = np.c_[xn, np.ones(3 * K)] * np.tile(z_ref, 3)[:, None]
    R_ref = np.broadcast_to(R_ref, (K, 3, 3))
    p_ref = np.broadcast_to(p_ref, (K, 3))
    Rr, pr = np.tile(R_ref, (3, 1, 1)), np.tile(p_ref, (3, 1))
    Xw = np.einsum("nij,nj->ni", Rr, Xr) + pr
    Xc = (Xw - p_cur) @ R_cur
    front = Xc[:, 2] > 1e-3
    uv = np.full((3 * K, 2), np.nan)
    if np.any(front):
        uv[front] = cam.project(Xc[front])
    c, du, dv = uv[:K], uv[K:2 * K], uv[2 * K:]
    return np.stack(((du - c) / step, (dv - c) / step), axis=2)


def search_levels(A: np.ndarray, max_level: int) -> np.ndarray:
    """SVO's search level: the lowest level at which the warped patch is magnified at most sqrt(3) times."""
    D = np.abs(np.linalg.det(A))
    lev = np.zeros(len(A), np.int64)
    for _ in range(max_level):
        up = D > 3.0
        lev += up & (lev < max_level)
        D = np.where(up, D * 0.25, D)
    return np.minimum(lev, max_level)


TILE = 32  # side of the stored reference patch per pyramid level (templates are sampled inside it)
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


def warped_templates(tiles: np.ndarray, A: np.ndarray, level: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reference patches (K, S, S) warped into the current image at the given levels: template pixel o
    (offset at the current level) samples the reference tile at A^-1 (o 2^level) (level-0 pixels), read
    from the reference level closest to that footprint. tiles: (K, levels, TILE, TILE) (reference_tiles).
    Returns the templates and a mask of those inside their tile."""
    K, n_lev = tiles.shape[:2]
    if K == 0:
        return np.zeros((0, _S, _S)), np.zeros(0, bool)
    Ainv = np.linalg.inv(A)
    lr = np.minimum(np.maximum(np.rint(0.5 * np.log2(np.abs(np.linalg.det(Ainv))) + level), 0), n_lev - 1).astype(np.int64)
    M = Ainv * np.exp2(level - lr)[:, None, None]  # current-level offsets -> reference-level offsets
    ox, oy = _GRID
    x = _TC + M[:, 0, 0, None, None] * ox + M[:, 0, 1, None, None] * oy
    y = _TC + M[:, 1, 0, None, None] * ox + M[:, 1, 1, None, None] * oy
    flat = tiles.reshape(K * n_lev, TILE, TILE)
    return bilinear(flat, np.arange(K) * n_lev + lr, x, y)


def translated_patches(img: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Bilinear samples (K, PATCH * PATCH) of img (2-D) at u (K, 2) plus the aligned patch's offsets. The
    patch only translates, so its samples share their fractional position: each patch is one gather of its
    (PATCH + 1)^2 integer pixels and one interpolation. A patch reaching beyond the image reads its
    nearest block (extrapolated; the caller rejects such patches)."""
    offsets, to_flat, last = _block_geometry(img.shape)
    xy = u - 0.5 * (PATCH - 1)
    # The block's corner, kept inside the image (fmin / fmax also map NaN there): a patch on the last
    # row or column reads it with weight 1.
    lo = np.fmin(np.fmax(np.floor(xy), 0.0), last)
    f = xy - lo
    fx, fy = f[:, 0, None, None], f[:, 1, None, None]
    B = img.ravel()[(lo @ to_flat).astype(np.int64)[:, None] + offsets]
    B = B.reshape(len(u), PATCH + 1, PATCH + 1).astype(np.float64)
    rows = B[:, :, :-1] + fx * (B[:, :, 1:] - B[:, :, :-1])  # along x, then along y
    return (rows[:, :-1] + fy * (rows[:, 1:] - rows[:, :-1])).reshape(len(u), PATCH * PATCH)


_BLOCKS: dict[tuple, tuple] = {}


def _block_geometry(shape: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For a row-major image of this (height, width): the flat offsets of a (PATCH + 1)^2 block of pixels,
    the (x, y) -> flat index weights and the last valid block corner (x, y)."""
    if shape not in _BLOCKS:
        h, w = shape
        r = np.arange(PATCH + 1)
        _BLOCKS[shape] = ((r[:, None] * w + r[None, :]).ravel(), np.array([1.0, w]),
                          np.array([w - PATCH - 1.0, h - PATCH - 1.0]))
    return _BLOCKS[shape]


class Templates:
    """Templates (K, S, S) (with their one-pixel border) prepared for align: inner pixels T (K, n), the
    textured mask (_texture at least min_texture) and, for textured rows, the position rows of H^-1 J^T
    (K, 2, n) of the Jacobian [dT/dx, dT/dy, T, 1] (computed once per template, whatever it is aligned
    from; `subset` takes rows without recomputing them)."""

    def __init__(self, templates: np.ndarray, min_texture: float = 4.0):
        T, J = _jacobian(templates)
        H = J.transpose(0, 2, 1) @ J
        self.T, self.textured = T, _texture(H, T.shape[1]) >= min_texture
        sub = np.flatnonzero(self.textured)
        # Textured H is positive definite (the brightness block: a patch with contrast is not constant).
        # The step of u is one matrix-vector product per patch (the brightness parameters are solved for
        # each step but not carried over).
        self.HJ = np.zeros((len(T), 2, T.shape[1]))
        if len(sub):
            self.HJ[sub] = (np.linalg.inv(H[sub]) @ J[sub].transpose(0, 2, 1))[:, :2]

    def subset(self, rows) -> Templates:
        out = object.__new__(Templates)
        out.T, out.textured, out.HJ = self.T[rows], self.textured[rows], self.HJ[rows]
        return out


def align(img: np.ndarray, templates: np.ndarray | Templates, uv: np.ndarray, iterations: int = 10,
          min_texture: float = 4.0, bounds: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse-compositional alignment of templates (K, S, S) (with their one-pixel border, or prepared
    as Templates, which then carry the texture test) in img from the positions uv (K, 2); bounds (K, 4):
    the region x_min, x_max, y_min, y_max each patch must stay in (default: the image; a PyramidAtlas
    level's). Model: I(x + u) = (1 + a) T(x) + b; the Jacobian [dT/dx, dT/dy, T, 1] and its Gauss-Newton
    matrix are the template's, computed once; per iteration u <- u - du. Returns positions, converged
    mask (the patch stayed inside the image, the step fell below 0.03 px, the template has texture:
    _texture at least min_texture) and the zero-mean NCC of the final patch with the template."""
    tpl = templates if isinstance(templates, Templates) else Templates(templates, min_texture)
    K = len(uv)
    img = np.ascontiguousarray(img)
    T, ok = tpl.T, tpl.textured.copy()
    u = np.asarray(uv, float).copy()
    sub = np.flatnonzero(ok)
    if bounds is None:
        bounds = np.tile([0.0, img.shape[1] - 1, 0.0, img.shape[0] - 1], (K, 1))
    # The aligned patch spans u +- half: its centre must stay in [lo, hi].
    half = 0.5 * (PATCH - 1)
    lo, hi = bounds[:, [0, 2]] + half, bounds[:, [1, 3]] - half

    # The active patches' arrays are compacted whenever some converge or leave their region.
    act = sub.copy()  # indices into 0..K-1
    ua, HJa, Ta, loa, hia = u[act], tpl.HJ[act], T[act], lo[act], hi[act]
    ok[sub] = False  # set again for those that converge
    for _ in range(iterations):
        if len(act) == 0:
            break
        inside = (ua >= loa).all(axis=1) & (ua <= hia).all(axis=1)
        step = (HJa @ (translated_patches(img, ua) - Ta)[:, :, None])[:, :, 0]
        ua = ua - step
        small = np.einsum("ki,ki->k", step, step) < 0.03 * 0.03
        ok[act[small & inside]] = True
        u[act] = ua
        keep = ~small & inside
        if not keep.all():
            act, ua, HJa, Ta, loa, hia = act[keep], ua[keep], HJa[keep], Ta[keep], loa[keep], hia[keep]
    ok &= (u >= lo).all(axis=1) & (u <= hi).all(axis=1)
    return u, ok, zncc(translated_patches(img, u), T)


def _jacobian(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inner pixels T (K, n) of patches P (K, S, S) with a one-pixel border, and the Jacobian (K, n, 4)
    [dT/dx, dT/dy, T, 1] of the model (1 + a) T(x + u) + b (central differences)."""
    K, n = len(P), (P.shape[1] - 2) * (P.shape[2] - 2)
    T = P[:, 1:-1, 1:-1].reshape(K, n)
    gx = 0.5 * (P[:, 1:-1, 2:] - P[:, 1:-1, :-2]).reshape(K, n)
    gy = 0.5 * (P[:, 2:, 1:-1] - P[:, :-2, 1:-1]).reshape(K, n)
    return T, np.stack((gx, gy, T, np.ones_like(T)), axis=2)


def _texture(H: np.ndarray, n: int) -> np.ndarray:
    """RMS gradient [grey levels / px] along the weakest direction: the smallest eigenvalue of the
    translation block of H after the brightness parameters are eliminated (its Schur complement), per pixel."""
    Hbb = H[:, 2:, 2:] + 1e-9 * np.eye(2)
    S = H[:, :2, :2] - H[:, :2, 2:] @ np.linalg.solve(Hbb, H[:, 2:, :2])
    return np.sqrt(np.maximum(np.linalg.eigvalsh(S)[:, 0], 0.0) / n)


def patch_texture(img: np.ndarray, px: np.ndarray) -> np.ndarray:
    """_texture of the level-0 patches of img centred on px (K, 2) (the test a reference patch must pass)."""
    ox, oy = _GRID
    P = bilinear(np.asarray(img)[None], np.zeros(len(px), np.int64), px[:, 0, None, None] + ox, px[:, 1, None, None] + oy)[0]
    T, J = _jacobian(P)
    return _texture(J.transpose(0, 2, 1) @ J, T.shape[1])


def zncc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Zero-mean normalized cross-correlation of rows (K, n); 0 for a constant row."""
    a = a - a.mean(axis=1, keepdims=True)
    b = b - b.mean(axis=1, keepdims=True)
    den = np.sqrt((a * a).sum(axis=1) * (b * b).sum(axis=1))
    return np.where(den > 1e-9, (a * b).sum(axis=1) / np.maximum(den, 1e-9), 0.0)
