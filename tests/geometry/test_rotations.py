"""Batched rotations (previo.geometry.rotations, numpy) against the per-element C++ ones (previo.geometry):
Exp, Log, hat, quaternion round trips, slerp."""

from __future__ import annotations

import numpy as np
from previo import geometry
from previo.geometry.rotations import hat, quat_to_rot, rot_to_quat, slerp, so3_exp, so3_log


def test_batched_rotations_match_previo_geometry():
    rng = np.random.default_rng(5)
    phi = np.vstack([rng.normal(size=(20, 3)), rng.normal(size=(5, 3)) * 1e-9, [[np.pi - 1e-6, 0, 0]]])
    R = so3_exp(phi)
    for i in range(phi.shape[0]):
        np.testing.assert_allclose(R[i], geometry.so3_exp(phi[i]), atol=1e-14)
        np.testing.assert_allclose(so3_exp(phi[i]), R[i], atol=1e-15)  # the one-vector path, same numbers
        np.testing.assert_array_equal(hat(phi[i]), hat(phi[i:i + 1])[0])
        np.testing.assert_allclose(so3_log(R[i:i + 1])[0], geometry.so3_log(R[i]), atol=1e-9)
    np.testing.assert_allclose(quat_to_rot(rot_to_quat(R)), R, atol=1e-15)
    q = rot_to_quat(R)
    # slerp halfway = Exp of half the relative rotation
    qh = slerp(q[:-1], q[1:], np.full(q.shape[0] - 1, 0.5))
    Rh = quat_to_rot(qh)
    d = so3_log(np.swapaxes(R[:-1], 1, 2) @ R[1:])
    np.testing.assert_allclose(Rh, R[:-1] @ so3_exp(0.5 * d), atol=1e-12)
