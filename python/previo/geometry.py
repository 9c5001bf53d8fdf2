"""SO(3) tools and NavState (Forster et al. section II), from the C++ core."""

from previo._core import (
    NavState,
    hat,
    nearest_rotation,
    right_jacobian,
    right_jacobian_inverse,
    so3_exp,
    so3_log,
    vee,
)

__all__ = [
    "NavState",
    "hat",
    "nearest_rotation",
    "right_jacobian",
    "right_jacobian_inverse",
    "so3_exp",
    "so3_log",
    "vee",
]
