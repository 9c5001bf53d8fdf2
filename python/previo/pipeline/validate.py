"""Checks of the settings against the data, at the pipeline's entry (docs/pipeline.md, Configuration):
what the config loader alone cannot know, e.g. the IMU's sample interval."""

from __future__ import annotations

import numpy as np


def check_imu_gap_setting(dt_ns: np.ndarray, max_imu_gap_s: float) -> None:
    """tracking.max_imu_gap_s must exceed the IMU's usual sample interval (twice its median): below it every
    sample is a "gap" and the run re-initializes without end."""
    if len(dt_ns) == 0:
        return
    median_s = float(np.median(dt_ns)) * 1e-9
    if max_imu_gap_s < 2 * median_s:
        raise ValueError(f"tracking.max_imu_gap_s = {max_imu_gap_s:g} s is below twice the IMU's median sample "
                         f"interval ({median_s * 1e3:.3g} ms): every sample would be a gap")
