"""Liu, "Visual Inertial SLAM using Inertial Preintegration" (2016): Euler angles (appendix A), Euler-angle
preintegration after Lupton & Sukkarieh (Algorithms 1-3) and its factor (eqs. 15-30), the naive full-rate
VIN (appendix B, eqs. 31-33), and the three-way comparison with Forster's manifold preintegration on one
simulated sequence (Table 1, Fig. 5). Derivations and deviations from the report: docs/liu.md.
"""

from previo._core import (
                          EulerImuFactor,
                          EulerPreintegratedImu,
                          GimbalLockError,
                          NaiveImuFactor,
                          add_naive_imu_chain,
                          euler_rate_matrix,
                          euler_rate_matrix_inverse,
                          euler_to_rotation,
                          rotation_to_euler,
)
from previo.liu.estimators import (
                          METHODS,
                          Estimate,
                          dead_reckoning,
                          frame_errors,
                          solve_incremental,
                          solve_one_off,
)
from previo.liu.sequence import LiuSequence, make_sequence

__all__ = [
    "METHODS", "Estimate", "EulerImuFactor", "EulerPreintegratedImu", "GimbalLockError", "LiuSequence",
    "NaiveImuFactor", "add_naive_imu_chain", "dead_reckoning", "euler_rate_matrix", "euler_rate_matrix_inverse",
    "euler_to_rotation", "frame_errors", "make_sequence", "rotation_to_euler", "solve_incremental", "solve_one_off",
]
