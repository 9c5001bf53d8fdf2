"""previo: visual-inertial navigation.

On-manifold IMU preintegration (Forster et al.), factor-graph smoothing, closed-form visual-inertial
initialization (Martinelli), simulation, dataset readers and evaluation. Conventions: docs/conventions.md.
"""

from previo._core import NavState
from previo.imu import ImuParams, PreintegratedImu
from previo.backend import Vio  # noqa: E402 (after ImuParams: the back-end imports previo.datasets)

__all__ = ["ImuParams", "NavState", "PreintegratedImu", "Vio"]
__version__ = "0.1.0"
