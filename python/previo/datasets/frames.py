"""Camera frames in memory: timestamps with images loaded lazily, on `image(i)`.

Images come from files (EuRoC cam0/data/*.png, read as stored by previo.datasets.png: 8-bit gray for EuRoC)
or from a loader function (ROS bags). Simulated datasets have stamps but no images (`has_images` is False)."""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

from previo.datasets.errors import DatasetError
from previo.datasets.png import read_image


class Frames:
    """t_ns (F,) int64 increasing; image files `paths` (F,) or a `loader(i) -> array`, or neither."""

    def __init__(self, t_ns, paths: list[str] | None = None, loader: Callable[[int], np.ndarray] | None = None):
        self.t_ns = np.asarray(t_ns, dtype=np.int64)
        self.paths = None if paths is None else [os.fspath(p) for p in paths]
        self._loader = loader
        if self.paths is not None and len(self.paths) != self.t_ns.shape[0]:
            raise ValueError("Frames: one path per timestamp")

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def has_images(self) -> bool:
        return self.paths is not None or self._loader is not None

    @property
    def rate_hz(self) -> float:
        return float(1e9 / np.median(np.diff(self.t_ns))) if len(self) > 1 else float("nan")

    @property
    def duration(self) -> float:
        return float((self.t_ns[-1] - self.t_ns[0]) * 1e-9) if len(self) else 0.0

    def image(self, i: int) -> np.ndarray:
        """The image of frame i (2-D uint8 for EuRoC). Raises DatasetError when it cannot be read."""
        if self._loader is not None:
            return self._loader(i)
        if self.paths is None:
            raise DatasetError("<frames>", f"frame {i}: this dataset has no images (timestamps only)")
        path = self.paths[i]
        if not os.path.exists(path):
            raise DatasetError(path, f"image of frame {i} (t = {self.t_ns[i]} ns) not found")
        return read_image(path, what=f"image of frame {i}")
