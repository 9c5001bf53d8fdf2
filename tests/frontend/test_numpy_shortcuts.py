"""The front-end's shortcuts around numpy's Python wrappers give numpy's own results, bit for bit (the
tracker's output must not change with them: docs/measurements/frontend_speed.md, the Python-side round)."""

from __future__ import annotations

import numpy as np
import pytest
from previo.frontend.camera_points import median, row_norms
from previo.frontend.keyframes import _shared
from previo.frontend.map_points import LandmarkMap


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_row_norms_are_np_linalg_norm(dtype):
    x = (np.random.default_rng(0).normal(size=(500, 3)) * 10.0 ** np.arange(-6, 6, 2.4)[:, None].repeat(100, 0)).astype(dtype)
    got, want = row_norms(x), np.linalg.norm(x, axis=1)
    assert got.dtype == want.dtype and np.array_equal(got, want)


def test_median_is_np_median():
    rng = np.random.default_rng(1)
    for n in range(1, 40):
        x = rng.lognormal(size=n) * 10.0 ** rng.uniform(-6, 6)
        assert median(x) == float(np.median(x)) and median(list(x)) == float(np.median(x))
    assert np.isnan(median([]))


def test_shared_tracks_are_np_intersect1d():
    """The keyframe's shared tracks: the same indices in the same (increasing id) order."""
    rng = np.random.default_rng(2)
    for _ in range(300):
        kf = rng.choice(500, rng.integers(0, 80), replace=False).astype(np.int64)
        cur = rng.choice(500, rng.integers(0, 80), replace=False).astype(np.int64)
        order = np.argsort(kf, kind="stable")
        _, i_kf, i_cur = np.intersect1d(kf, cur, assume_unique=True, return_indices=True)
        got = _shared(order, kf[order], cur)
        assert np.array_equal(got[0], i_kf) and np.array_equal(got[1], i_cur)


def test_map_rows_follow_additions_and_removals():
    m = LandmarkMap()
    assert m.rows([3, 4]).tolist() == [-1, -1] and m.rows([]).shape == (0,)
    k = m.add_keyframe(0, np.eye(3), np.zeros(3))
    ids = np.array([40, 7, 19, 3, 88])
    m.add(ids, np.ones((5, 3)), k, np.zeros((5, 2)), np.zeros((5, 3, 32, 32)), 0, 1)
    m.add([5, 100], np.ones((2, 3)), k, np.zeros((2, 2)), np.zeros((2, 3, 32, 32)), 0, 1)
    m.remove([19, 100])
    row = {int(i): r for r, i in enumerate(m.ids)}
    query = np.array([88, 19, 2, 3, 5, 1000, 40, 7, 100, -1])
    assert m.rows(query).tolist() == [row.get(int(i), -1) for i in query]
    assert 88 in m and 19 not in m
    with pytest.raises(ValueError, match="already in the map: \\[7\\]"):
        m.add([7, 6], np.ones((2, 3)), k, np.zeros((2, 2)), np.zeros((2, 3, 32, 32)), 0, 1)
