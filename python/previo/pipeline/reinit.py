"""The gauge of a re-initialization (docs/pipeline.md, Tracking loss): the last estimate before the loss,
carried with the IMU to the frame where the new segment starts, so that the motion during the loss is kept
rather than dropped (2 s of black frames: the trajectory moved 0.02 m where the vehicle moved 0.18 m)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo.backend import KeyframeState


@dataclass
class CarriedReference:
    state: KeyframeState  # the reference at the new segment's first frame
    sigma_pos: float  # the re-initialization's position prior, inflated by the propagation [m]
    message: str  # for the `reinit_reference` event


def carry_reference(ref: KeyframeState, t_ref: int, t_new: int, imu, params, gaps, sigma_pos: float
                    ) -> CarriedReference:
    """ref (an estimate at t_ref) IMU-propagated to t_new at its bias, with the preintegration's position
    uncertainty added to sigma_pos; held (and said so) when the IMU does not cover [t_ref, t_new] or has a
    gap inside it (gaps: (start, end) ns pairs)."""
    dt = (t_new - t_ref) * 1e-9
    covered = imu.t[0] <= t_ref < t_new <= imu.t[-1] and not any(t_ref < b and a < t_new for a, b in gaps)
    if not covered:
        return CarriedReference(ref, sigma_pos, f"position held from {dt:.3f} s before (no IMU over the loss to "
                                                 f"propagate it), prior sigma {sigma_pos:.3g} m")
    pim = imu.preintegrate(params, t_ref, t_new, ref.bias_acc, ref.bias_gyro)
    R, p, v = pim.predict(ref.R, ref.p, ref.v, ref.bias_acc, ref.bias_gyro)
    extra = float(np.sqrt(np.trace(np.asarray(pim.covariance)[3:6, 3:6])))
    sigma = float(np.hypot(sigma_pos, extra))
    moved = float(np.linalg.norm(np.asarray(p) - np.asarray(ref.p)))
    return CarriedReference(KeyframeState(R, p, v, ref.bias_acc, ref.bias_gyro), sigma,
                            f"reference IMU-propagated over the {dt:.3f} s since the loss: moved {moved:.3f} m, "
                            f"prior sigma {sigma:.3g} m")
