"""Rendered camera images: a textured box room seen by the calibrated camera (the front-end's test input).

The room is an axis-aligned box (default 6 x 6 x 3 m, x and y in [-3, 3], z in [0, 3]) whose six faces
carry a texture: procedural (many grey-level rectangles and polygons at scales of 2-40 cm, i.e. many
corners) or tiles cut from real images (e.g. the EuRoC frames in ../shared/data). An image is rendered by
ray casting, per pixel, against the box:

* the unit ray of every pixel is computed once per camera from the distorted pixel grid, by the camera
  model's undistortion (previo.datasets.camera.CameraModel), so distortion is exact by construction;
* per frame the rays are rotated to the world, the exit distance of each ray from the box is the
  smallest of the three per-axis plane distances, and the hit point's face coordinates index a texture
  atlas, sampled bilinearly with cv2.remap at the mip level of the pixel's footprint (trilinear between
  levels: no aliasing on far or grazing walls);
* optional motion blur averages `blur_samples` renders over the exposure window centred on the frame
  time, then a per-frame gain (exposure flicker) and Gaussian pixel noise are applied, and the result is
  rounded to 8 bits.

Ground truth for the front-end's tests: `surface_points` (the 3D point a pixel sees) and `project` (the
true pixel of a 3D point) with the same camera model.
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass

import cv2
import numpy as np

# Stored (uncompressed, unfiltered) PNGs, like EuRoC's own cam0 files (362 KB for 752 x 480): decoding is
# then 0.4 ms instead of 3-4 ms for zlib-compressed ones, which the pipeline's speed would otherwise measure.
PNG_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, 0, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE]

# In-plane axes (a, b) of the faces normal to axis k: texture u along a, v along b
# (x-faces: y, z; y-faces: x, z; floor and ceiling: x, y).
_A_AX = (1, 0, 0)
_B_AX = (2, 2, 1)


@dataclass(frozen=True)
class Room:
    """Axis-aligned box lo <= x <= hi in the world frame [m]; texel: texture resolution [m]."""

    lo: tuple = (-3.0, -3.0, 0.0)
    hi: tuple = (3.0, 3.0, 3.0)
    texel: float = 0.005

    def __post_init__(self):
        lo, hi = np.asarray(self.lo, float), np.asarray(self.hi, float)
        if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
            raise ValueError(f"Room needs lo < hi in every axis, got lo={self.lo}, hi={self.hi}")
        if not self.texel > 0:
            raise ValueError(f"Room.texel must be > 0, got {self.texel}")

    def face_shape(self, k: int) -> tuple[int, int]:
        """(height, width) in texels of the faces normal to axis k."""
        size = np.asarray(self.hi) - np.asarray(self.lo)
        return int(np.ceil(size[_B_AX[k]] / self.texel)), int(np.ceil(size[_A_AX[k]] / self.texel))

    def contains(self, p, margin: float = 0.0) -> bool:
        p = np.asarray(p, float)
        return bool(np.all(p > np.asarray(self.lo) + margin) and np.all(p < np.asarray(self.hi) - margin))


def procedural_face(shape: tuple[int, int], rng: np.random.Generator, texel: float) -> np.ndarray:
    """A float32 face texture: a smooth background and many filled rectangles, rotated quads and discs of
    random grey level, 2-40 cm across, 250 per square metre, blurred by one texel (the corners a tracker needs)."""
    h, w = shape
    img = np.full((h, w), 128, np.float32)
    low = cv2.resize(rng.uniform(60, 200, (max(h // 100, 2), max(w // 100, 2))).astype(np.float32), (w, h),
                     interpolation=cv2.INTER_CUBIC)
    img[:] = low
    n = int(250 * h * w * texel * texel)  # 250 shapes per square metre
    sizes = np.exp(rng.uniform(np.log(0.02), np.log(0.4), n)) / texel
    centers = rng.uniform((0, 0), (w, h), (n, 2))
    levels = rng.uniform(10, 245, n)
    kinds = rng.integers(0, 3, n)
    angles = rng.uniform(0, np.pi, n)
    aspect = rng.uniform(0.4, 1.0, n)
    for c, s, g, kind, ang, asp in zip(centers, sizes, levels, kinds, angles, aspect):
        if kind == 2:
            cv2.circle(img, (int(c[0]), int(c[1])), max(int(s / 2), 1), float(g), -1, cv2.LINE_AA)
            continue
        hw, hh = s / 2, s * asp / 2
        ca, sa = (1.0, 0.0) if kind == 0 else (np.cos(ang), np.sin(ang))
        corners = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]]) @ np.array([[ca, sa], [-sa, ca]]) + c
        cv2.fillConvexPoly(img, np.round(corners * 16).astype(np.int32), float(g), cv2.LINE_AA, 4)
    return cv2.GaussianBlur(img, (0, 0), 1.0)


def image_face(shape: tuple[int, int], rng: np.random.Generator, images: list[np.ndarray], tile: int = 240) -> np.ndarray:
    """A float32 face texture tiled with random tile x tile crops of real grey images."""
    h, w = shape
    img = np.empty((h, w), np.float32)
    for y in range(0, h, tile):
        for x in range(0, w, tile):
            src = images[rng.integers(len(images))]
            sy, sx = rng.integers(0, src.shape[0] - tile + 1), rng.integers(0, src.shape[1] - tile + 1)
            crop = src[sy:sy + tile, sx:sx + tile]
            img[y:y + tile, x:x + tile] = crop[: min(tile, h - y), : min(tile, w - x)]
    return img


class RoomTexture:
    """The six face textures of a room packed into one atlas (faces stacked, edge-replicated padding),
    with mip levels. Face f = 2 k + s is the face normal to axis k at lo (s = 0) or hi (s = 1).
    source: "procedural", or a folder / glob of grey images to cut tiles from."""

    PAD = 16
    LEVELS = 3  # footprints up to 4 texels (2 cm at texel 5 mm: a far wall at grazing view)
    SCALE = 256.0  # atlas units per grey level

    def __init__(self, room: Room, seed: int = 0, source: str = "procedural"):
        rng = np.random.default_rng(seed)
        if source == "procedural":
            make = lambda shape: procedural_face(shape, rng, room.texel)
        else:
            pattern = os.path.join(source, "*.png") if os.path.isdir(source) else source
            files = sorted(glob.glob(pattern))
            if not files:
                raise FileNotFoundError(f"texture source {source}: no images found")
            read = [cv2.imread(f, cv2.IMREAD_GRAYSCALE) for f in files]
            bad = [f for f, im in zip(files, read) if im is None or min(im.shape) < 240]
            if bad:
                raise ValueError(f"texture source {source}: unreadable or smaller than 240x240: {bad[0]}")
            images = [np.asarray(im) for im in read]
            make = lambda shape: image_face(shape, rng, images)
        p = self.PAD
        faces = []
        for f in range(6):
            tex = make(room.face_shape(f // 2))
            faces.append(cv2.copyMakeBorder(tex, p, p, p, p, cv2.BORDER_REPLICATE))
        width = max(t.shape[1] for t in faces)
        self.face_hw = np.array([[t.shape[0] - 2 * p, t.shape[1] - 2 * p] for t in faces], float)
        self.row_offset = np.cumsum([0] + [t.shape[0] for t in faces[:-1]]).astype(float) + p
        atlas = np.zeros((sum(t.shape[0] for t in faces), width), np.float32)
        for t, r in zip(faces, self.row_offset):
            atlas[int(r) - p:int(r) - p + t.shape[0], : t.shape[1]] = t
        levels = [atlas]
        for _ in range(self.LEVELS - 1):
            levels.append(cv2.pyrDown(levels[-1]))
        # Stored as uint16 in 1/256 grey levels: cv2.remap reads half the memory of float32 (2x faster here)
        # and the quantization (1/256 grey level) is far below the rendered noise.
        self.levels = [np.clip(np.rint(lv * self.SCALE), 0, 65535).astype(np.uint16) for lv in levels]

    def sample(self, face: np.ndarray, u: np.ndarray, v: np.ndarray, lod: np.ndarray) -> np.ndarray:
        """Texture values at face coordinates (u, v) [texels] (inside the face: the padding absorbs the
        bilinear footprint) with level of detail lod = log2(footprint), trilinear between mip levels (hat
        weights max(0, 1 - |lod - level|)); all (H, W) arrays, H and W < 32767 (cv2.remap)."""
        x = u + np.float32(self.PAD)
        y = v + np.take(self.row_offset.astype(np.float32), face)
        lod = np.clip(lod, 0, self.LEVELS - 1)
        out = np.zeros(x.shape, np.float32)
        for lvl in range(self.LEVELS):
            w = np.maximum(np.float32(1) - np.abs(lod - np.float32(lvl)), np.float32(0))
            if not np.any(w > 0):
                continue
            s = np.float32(0.5**lvl)
            half = np.float32(0.5 * s - 0.5)
            vals = cv2.remap(self.levels[lvl], x * s + half, y * s + half, cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REPLICATE)
            out += w * vals
        return out * np.float32(1.0 / self.SCALE)


_RAYS_CACHE: dict = {}


def _pixel_rays(camera) -> tuple[np.ndarray, np.ndarray, float]:
    """Unit rays (3, P) of the pixel grid (row-major), angular pixel pitch (P,) [rad], and the largest
    normalized radius of the image (points beyond it are outside the field of view); cached per camera."""
    key = (tuple(camera.intrinsics), camera.distortion_model, tuple(camera.distortion), tuple(camera.resolution))
    if key not in _RAYS_CACHE:
        if len(_RAYS_CACHE) >= 4:
            _RAYS_CACHE.clear()
        _RAYS_CACHE[key] = _grid_rays(camera)
    return _RAYS_CACHE[key]


def _grid_rays(camera) -> tuple[np.ndarray, np.ndarray, float]:
    w, h = camera.resolution
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    xn = camera.pixel_to_normalized(np.c_[u.ravel(), v.ravel()])
    rays = np.c_[xn, np.ones(len(xn))]
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    grid = rays.reshape(h, w, 3)
    rays = np.ascontiguousarray(rays.T, dtype=np.float32)  # (3, P): row-wise arithmetic is fast in numpy
    du = np.linalg.norm(np.diff(grid, axis=1), axis=2)
    dv = np.linalg.norm(np.diff(grid, axis=0), axis=2)
    du = np.concatenate([du, du[:, -1:]], axis=1)
    dv = np.concatenate([dv, dv[-1:, :]], axis=0)
    pitch = np.sqrt(du * dv).ravel().astype(np.float32)
    return rays, pitch, float(np.max(np.linalg.norm(xn, axis=1)))


class Renderer:
    """Renders the room for a calibration with `.camera` (CameraModel with a resolution) and `.T_BC`
    (the camera pose in the body frame), e.g. previo.datasets.calibration.Calibration."""

    def __init__(self, calibration, room: Room | None = None, texture: RoomTexture | None = None, seed: int = 0):
        self.camera = calibration.camera
        if self.camera.resolution is None:
            raise ValueError("rendering needs the camera resolution (calibration.camera.resolution is None)")
        self.T_BC = np.asarray(calibration.T_BC, float)
        self.room = room or Room()
        self.texture = texture or RoomTexture(self.room, seed)
        self.rays, self.pitch, self.max_radius = _pixel_rays(self.camera)
        self._lo = np.asarray(self.room.lo, float)
        self._hi = np.asarray(self.room.hi, float)

    def camera_pose(self, R_WB, p_WB) -> tuple[np.ndarray, np.ndarray]:
        """(R_WC, p_WC) of the camera for the body pose (R_WB, p_WB)."""
        R_WB, p_WB = np.asarray(R_WB, float), np.asarray(p_WB, float)
        return R_WB @ self.T_BC[:3, :3], p_WB + R_WB @ self.T_BC[:3, 3]

    def _cast(self, rays_c: np.ndarray, R_WC: np.ndarray, p_WC: np.ndarray):
        """Box exit of unit camera rays (3, P): world points (3, P), face index 2 k + (d_k > 0) of the axis k
        the ray exits through, |d_k| (cosine of incidence), distance; float32 (rendering) or float64.
        Per axis the exit distance is max((hi - o) / d, (lo - o) / d) (the positive one; inf for d = 0).
        Written with elementwise arithmetic only: np.where and a (3, 3) @ (3, P) product cost 10x more
        per element here."""
        if not self.room.contains(p_WC):
            raise ValueError(f"camera at {np.round(p_WC, 3).tolist()} is outside the room {self.room.lo}-{self.room.hi}")
        dt = rays_c.dtype
        R = R_WC.astype(dt)
        d = [R[i, 0] * rays_c[0] + R[i, 1] * rays_c[1] + R[i, 2] * rays_c[2] for i in range(3)]
        hi = (self._hi - p_WC).astype(dt)
        lo = (self._lo - p_WC).astype(dt)
        with np.errstate(divide="ignore", invalid="ignore"):
            tk = []
            for i in range(3):
                inv = dt.type(1) / d[i]
                tk.append(np.maximum(hi[i] * inv, lo[i] * inv))
        t = np.minimum(np.minimum(tk[0], tk[1]), tk[2])
        is1 = (tk[1] == t) & (tk[0] != t)
        is2 = (tk[2] == t) & (tk[0] != t) & (tk[1] != t)
        is0 = ~(is1 | is2)
        k = is1.astype(np.int8) + 2 * is2.astype(np.int8)
        dk = d[0] * is0 + d[1] * is1 + d[2] * is2
        X = np.stack([p_WC[i].astype(dt) + t * d[i] for i in range(3)])
        face = 2 * k + (dk > 0)
        return X, face, k, np.abs(dk), t

    def render_albedo(self, R_WB, p_WB) -> np.ndarray:
        """The noise-free image (float32, height x width, 0-255) at one body pose."""
        R_WC, p_WC = self.camera_pose(R_WB, p_WB)
        X, face, k, cos_inc, t = self._cast(self.rays, R_WC, p_WC)
        s = np.float32(1.0 / self.room.texel)
        lo = self._lo.astype(np.float32)
        x0, x1, x2 = (X[0] - lo[0]) * s, (X[1] - lo[1]) * s, (X[2] - lo[2]) * s
        k0, k2 = k == 0, k == 2
        u = x0 + k0 * (x1 - x0)  # x-faces: y; others: x
        v = x2 + k2 * (x1 - x2)  # floor and ceiling: y; walls: z
        footprint = t * self.pitch * s / np.maximum(cos_inc, np.float32(0.05))
        lod = np.log2(np.maximum(footprint, np.float32(1.0)))
        shape = self.camera.resolution[::-1]
        return self.texture.sample(face.reshape(shape), u.reshape(shape), v.reshape(shape), lod.reshape(shape))

    def render(self, R_WB, p_WB, rng: np.random.Generator, gain_sigma: float = 0.0, noise_sigma: float = 0.0) -> np.ndarray:
        """uint8 image at the body pose(s): R_WB (3, 3) or (S, 3, 3) and p_WB (3,) or (S, 3); several poses
        (sub-exposure samples) are averaged (motion blur). Gain ~ 1 + N(0, gain_sigma), noise N(0, noise_sigma)."""
        Rs = np.asarray(R_WB, float).reshape(-1, 3, 3)
        ps = np.asarray(p_WB, float).reshape(-1, 3)
        img = self.render_albedo(Rs[0], ps[0])
        for R, p in zip(Rs[1:], ps[1:]):
            img += self.render_albedo(R, p)
        if len(Rs) > 1:
            img *= np.float32(1.0 / len(Rs))
        if gain_sigma > 0:
            img = img * np.float32(1.0 + gain_sigma * rng.standard_normal())
        if noise_sigma > 0:
            img = img + np.float32(noise_sigma) * rng.standard_normal(img.shape, dtype=np.float32)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def surface_points(self, R_WB, p_WB, pixels) -> np.ndarray:
        """World points (N, 3) on the room's surface seen at the distorted pixels (N, 2)."""
        R_WC, p_WC = self.camera_pose(R_WB, p_WB)
        xn = self.camera.pixel_to_normalized(np.asarray(pixels, float).reshape(-1, 2))
        rays = np.c_[xn, np.ones(len(xn))]
        return self._cast((rays / np.linalg.norm(rays, axis=1, keepdims=True)).T, R_WC, p_WC)[0].T

    def project(self, R_WB, p_WB, X_W) -> tuple[np.ndarray, np.ndarray]:
        """True pixels (N, 2) of world points (N, 3) and their visibility (in front, inside the field of view
        and the image; the room is convex, so nothing on its surface is occluded from inside)."""
        R_WC, p_WC = self.camera_pose(R_WB, p_WB)
        P_C = (np.asarray(X_W, float).reshape(-1, 3) - p_WC) @ R_WC
        uv, front = self.camera.project(P_C)
        z = np.where(front, P_C[:, 2], 1.0)
        radius = np.linalg.norm(P_C[:, :2] / z[:, None], axis=1)
        return uv, front & (radius <= self.max_radius) & self.camera.in_image(uv)


def frame_stamps(times, t0_ns: int = 0) -> np.ndarray:
    """int64 nanosecond stamps t0_ns + round(times * 1e9) of trajectory times [s]."""
    return int(t0_ns) + np.rint(np.asarray(times, float) * 1e9).astype(np.int64)


def render_frames(renderer: Renderer, trajectory, times, seed: int = 0, exposure_s: float = 0.0,
                  blur_samples: int = 5, gain_sigma: float = 0.02, noise_sigma: float = 2.0, t0_ns: int = 0):
    """Yields (t_ns, uint8 image) for the trajectory (an object with evaluate(t) -> .R, .p, e.g.
    previo.sim.trajectory.ContinuousTrajectory) at times [s]; exposure_s > 0 adds motion blur over
    [t - exposure_s/2, t + exposure_s/2] with blur_samples poses. Deterministic for a seed."""
    times = np.asarray(times, float)
    if times.ndim != 1 or np.any(np.diff(times) <= 0):
        raise ValueError("render times must be a 1-D strictly increasing array of seconds")
    if exposure_s < 0 or blur_samples < 1:
        raise ValueError(f"exposure_s must be >= 0 and blur_samples >= 1, got {exposure_s}, {blur_samples}")
    rng = np.random.default_rng(seed)
    offsets = (np.linspace(-0.5, 0.5, blur_samples) * exposure_s) if exposure_s > 0 else np.zeros(1)
    for t, t_ns in zip(times, frame_stamps(times, t0_ns)):
        s = trajectory.evaluate(t + offsets)
        yield int(t_ns), renderer.render(s.R, s.p, rng, gain_sigma, noise_sigma)


def render_sequence(trajectory, times, calibration, out_dir, room: Room | None = None, texture_source: str = "procedural",
                    seed: int = 0, exposure_s: float = 0.0, blur_samples: int = 5, gain_sigma: float = 0.02,
                    noise_sigma: float = 2.0, t0_ns: int = 0, camera: str = "cam0", progress=None) -> list[int]:
    """Renders the trajectory at times [s] and writes out_dir/<camera>/data/<t_ns>.png, data.csv and
    sensor.yaml in the EuRoC ASL layout (out_dir is the `mav0` folder). Returns the stamps [ns].
    progress: optional callable(i, n) called after each frame."""
    from previo.datasets.calibration import write_camera_yaml

    room = room or Room()
    renderer = Renderer(calibration, room, RoomTexture(room, seed, texture_source))
    cam_dir = os.path.join(os.fspath(out_dir), camera)
    os.makedirs(os.path.join(cam_dir, "data"), exist_ok=True)
    stamps = []
    n = len(times)
    for i, (t_ns, img) in enumerate(render_frames(renderer, trajectory, times, seed, exposure_s, blur_samples,
                                                  gain_sigma, noise_sigma, t0_ns)):
        if not cv2.imwrite(os.path.join(cam_dir, "data", f"{t_ns}.png"), img, PNG_PARAMS):
            raise OSError(f"could not write {os.path.join(cam_dir, 'data', f'{t_ns}.png')}")
        stamps.append(t_ns)
        if progress is not None:
            progress(i + 1, n)
    with open(os.path.join(cam_dir, "data.csv"), "w", encoding="utf-8") as f:
        f.write("#timestamp [ns],filename\n")
        f.writelines(f"{t},{t}.png\n" for t in stamps)
    rate = getattr(calibration, "camera_rate_hz", None)
    write_camera_yaml(os.path.join(cam_dir, "sensor.yaml"), calibration.camera, calibration.T_BC, rate)
    return stamps
