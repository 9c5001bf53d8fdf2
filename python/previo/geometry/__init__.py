"""Rotations: the one home of SO(3) in Python (Forster et al. section II).

This module: one rotation per call, from the C++ core (SO(3) tools, NavState). previo.geometry.rotations:
the same maps batched in numpy over whole streams ((..., 3) vectors, (..., 3, 3) matrices), and Hamilton
quaternions (w, x, y, z; docs/conventions.md).
"""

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
