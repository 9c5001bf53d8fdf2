"""The IMU screen (pipeline/imu_screen.py) takes the local median only where a sample is far from its
window's minimum or maximum: it flags the samples, with the deviations, that the median of every
window flags (scipy's median_filter over the whole stream, edge-padded), spikes at both ends included."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import median_filter

from previo.datasets import ImuData
from previo.pipeline.imu_screen import HALF_WINDOW, _beyond_local_median, screen_imu


def _by_every_median(x: np.ndarray, bound: float):
    dev = np.abs(x - median_filter(x, size=(2 * HALF_WINDOW + 1, 1), mode="nearest")).max(axis=1)
    k = np.flatnonzero(dev > bound)
    return k, dev[k]


@pytest.mark.parametrize("seed", range(4))
def test_the_flagged_samples_are_those_of_the_median_of_every_window(seed):
    rng = np.random.default_rng(seed)
    n = 5000
    x = rng.normal(0.0, 3.0, (n, 3)) + np.linspace(0, 40, n)[:, None]  # noise on a ramp
    k = np.r_[0, 1, 3, rng.integers(6, n - 6, 30), n - 4, n - 2, n - 1]
    x[k, rng.integers(0, 3, k.size)] += rng.choice([-1, 1], k.size) * rng.uniform(20, 120, k.size)
    x[2000:2004] += 90.0  # a shock that lasts (not a lone sample)
    for bound in (10.0, 50.0):
        got, want = _beyond_local_median(x, bound), _by_every_median(x, bound)
        assert want[0].size > 5 and np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_a_clean_stream_is_returned_as_it_is():
    t = np.arange(2000, dtype=np.int64) * 5_000_000
    rng = np.random.default_rng(0)
    imu = ImuData(t, rng.normal(0, 0.01, (2000, 3)), rng.normal(0, 0.1, (2000, 3)) + [0, 0, 9.81])
    out, events = screen_imu(imu)
    assert out is imu and events == []
