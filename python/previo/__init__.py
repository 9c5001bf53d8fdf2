"""previo: visual-inertial navigation.

On-manifold IMU preintegration (Forster et al.), factor-graph smoothing, closed-form visual-inertial
initialization (Martinelli), simulation, dataset readers and evaluation. Conventions: docs/conventions.md.

The top-level names are imported on first use (PEP 562), so that `import previo` (and `previo --help`)
does not load the compiled core, numpy and the back-end.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the same names, for type checkers
    from previo._core import NavState
    from previo.backend import Vio
    from previo.imu import ImuParams, PreintegratedImu

__all__ = ["ImuParams", "NavState", "PreintegratedImu", "Vio"]
__version__ = "0.1.0"

_HOMES = {"NavState": "previo._core", "ImuParams": "previo.imu", "PreintegratedImu": "previo.imu",
          "Vio": "previo.backend"}


def __getattr__(name: str):
    if name in _HOMES:
        value = getattr(importlib.import_module(_HOMES[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'previo' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
