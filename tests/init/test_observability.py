"""Theorems 1-2, numerically: on a noise-free 2 s martinelli-vi window the batch information of the bearings
has a 4-dimensional null space, spanned by global translation and yaw; biases, |g| and (when unknown) the
camera-IMU transform are observable."""

import numpy as np
import pytest
from previo.init.observability import observability
from previo.sim.martinelli_vi import martinelli_vi_run


@pytest.fixture(scope="module")
def run():
    return martinelli_vi_run(0, 2.1, imu_noise=False, camera_noise=False)


@pytest.mark.parametrize("calibration", [False, True])
def test_null_space_is_translation_and_yaw(run, calibration):
    r = observability(run, 2.0, calibration=calibration)
    n = len(r.names)
    assert n - r.rank == 4
    sv = r.singular_values / r.singular_values[0]
    assert sv[r.rank - 1] > 1e-6 and sv[r.rank] < 1e-9  # a gap of > 3 decades at the threshold
    assert np.max(r.principal_angles_deg) < 1e-3        # the numerical null space is the expected one
    observable = [k for k, name in enumerate(r.names)
                  if name.startswith(("ba_", "bg_", "tBC_", "phiBC_")) or name in ("g", "phi0_x", "phi0_y")]
    if not calibration:
        assert not any(r.names[k].startswith("tBC") for k in observable)
    # roll/pitch, biases, gravity magnitude and calibration have no null-space component (the world-frame
    # velocity does: yaw rotates it; its body-frame version is observable) ...
    np.testing.assert_array_less(r.unobservable_part[observable], 1e-6)
    # ... while yaw does
    assert r.unobservable_part[r.names.index("phi0_z")] > 0.1


def test_scale_bound_scales_with_the_bearing_noise_and_shrinks_with_the_window():
    import dataclasses

    from previo.init.observability import scale_bound

    run = martinelli_vi_run(1, 2.1, imu_noise=False, camera_noise=False)
    b1 = scale_bound(run, 0.5)
    half = dataclasses.replace(run, bearing_sigma=run.bearing_sigma / 2)
    assert abs(scale_bound(half, 0.5) / b1 - 0.5) < 1e-6        # the bound is linear in sigma
    assert scale_bound(run, 2.0) < 0.5 * b1                     # longer windows constrain the scale more
    assert scale_bound(run, 0.5, known_biases=False) >= b1      # unknown biases can only lose information
    # section VI's 0.5 s window at 1 deg: the bound is far above the paper's 8% (docs/martinelli.md)
    assert b1 > 0.5
