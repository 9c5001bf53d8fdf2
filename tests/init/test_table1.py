"""Martinelli Table I and Properties 1, 2, 4, 6 from the null space of Xi on noise-free motions
(previo.init.table1 builds the windows straight from eq. 9). Relative singular-value threshold 1e-9: the
smallest nonzero singular value in these cases is >= 2e-4, the null ones <= 1e-15."""

import numpy as np
import pytest
from previo.init import resolvability, window_from_trajectory
from previo.init.table1 import (
    LANDMARKS,
    MOTIONS,
    TABLE1,
    case,
    frame_times,
    motion,
    property2_layout,
    property4_layout,
)


@pytest.mark.parametrize("row", TABLE1, ids=lambda r: r.label)
def test_every_row_of_table1(row):
    for kind in (MOTIONS if row.motion == "any" else (row.motion,)):
        for ni, nf in row.cases:
            r = case(kind, ni, nf)
            assert r.count == row.paper, f"{kind} n_i={ni} N_f={nf}: {r.reason}"
            # the threshold is not borderline: a clear gap separates null from nonzero singular values
            sv = np.concatenate([r.singular_values, np.zeros(max(0, 6 + ni * nf - r.singular_values.size))])
            rank = sv.size - r.nullity
            if rank < sv.size:
                assert sv[rank] < 1e-12 * sv[0]
            if rank > 0:
                assert sv[rank - 1] > 1e-5 * sv[0]


@pytest.mark.parametrize("kind", MOTIONS)
def test_property1_lower_bounds_on_the_nullity(kind):
    for nf in (1, 2, 3):
        assert case(kind, 2, nf).nullity >= 3
        assert case(kind, 3, nf).nullity >= 1
    if kind != "varying":  # constant acceleration (and its special case, constant speed)
        for ni in (4, 5, 6):
            for nf in (1, 2, 3):
                assert case(kind, ni, nf).nullity >= 1


def test_property1_constant_acceleration_null_vector_is_the_scaled_solution():
    # Re-derived eq. (18): with constant acceleration a, n0 = [A, V, lambda] (A = R_1^T a, V and the depths
    # of the true solution) is in N(Xi): scaling the scene by s and setting G(s) = G + (s - 1) A keeps
    # every equation, so |G(s)| = g picks s = 1 and one other s (two solutions).
    traj = motion("constant-acceleration")
    t = frame_times(5)
    w = window_from_trajectory(traj, t, LANDMARKS[:2])
    r = resolvability(w)
    assert r.nullity == 1
    s = traj.evaluate(t)
    R1 = s.R[0]
    A = R1.T @ s.a[0]
    V = R1.T @ s.v[0]
    depths = [np.linalg.norm(s.R[j].T @ (f - s.p[j])) for j in range(5) for f in LANDMARKS[:2]]
    n0 = np.concatenate([A, V, depths])
    n0 /= np.linalg.norm(n0)
    n = r.null_space[:, 0]
    assert abs(abs(n @ n0) - 1.0) < 1e-9


def test_property2_degenerate_layouts_make_the_nullity_exceed_one():
    assert property2_layout(None).nullity == 1
    r = property2_layout("span")
    assert r.nullity >= 2 and r.count == "infinite", r.reason
    r = property2_layout("parallel")
    assert r.nullity >= 2 and r.count == "infinite"
    assert "parallel bearings in frame 2" in r.reason


def test_property4_coplanar_motion_and_feature_make_the_nullity_exceed_one():
    assert property4_layout(False).nullity == 1
    r = property4_layout(True)
    assert r.nullity >= 2 and r.count == "infinite", r.reason


def test_property6_constant_speed_leaves_gravity_determined():
    # Infinite solutions, but with N_f >= 2 every null vector has a zero G part: roll and pitch are unique.
    for ni, nf in ((3, 2), (4, 2), (5, 2), (6, 3)):
        r = case("constant-speed", ni, nf)
        assert r.count == "infinite"
        assert np.abs(r.null_space[:3]).max() < 1e-9


def test_property6_does_not_hold_with_a_single_feature():
    # Measured here (docs/martinelli.md): with N_f = 1 and constant speed, N(Xi) has dimension 2 for every
    # n_i and its G part has rank 1, so |G| = g leaves two gravity directions, not one.
    for ni in (4, 5, 6, 8):
        r = case("constant-speed", ni, 1)
        assert r.nullity == 2
        sv = np.linalg.svd(r.null_space[:3], compute_uv=False)
        assert sv[0] > 0.1 and sv[1] < 1e-9
