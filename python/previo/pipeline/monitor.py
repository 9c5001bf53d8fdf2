"""Consistency monitor (docs/pipeline.md, Consistency): after each keyframe update, the fixed-lag window's
final cost per residual, 2 cost / m with m = 2 x the window's observations + 15 per keyframe (IMU and bias
factors), is ~1 or below when the estimate fits its measurements at their stated noise. When the median of
the last `RUN` values exceeds `LIMIT`, an `inconsistent` event is recorded and logged (once, until it falls
under LIMIT / 2 again): the estimate has stopped fitting (a camera-IMU time offset, wrong noise settings,
swapped images)."""

from __future__ import annotations

import math
from collections import deque

from previo.frontend.camera_points import median

RUN = 5  # keyframe updates in the median
LIMIT = 4.0  # normalized cost per residual


class ConsistencyMonitor:
    def __init__(self, window: int):
        self.obs: deque = deque(maxlen=window)  # observations per keyframe in the smoother's window
        self.values: deque = deque(maxlen=RUN)
        self.alarmed = False
        self.history: list[tuple[int, float]] = []  # (t_ns, normalized cost) per update

    def update(self, t_ns: int, final_cost: float, observations: int) -> str | None:
        """Records one update; returns the event message when the window starts to misfit, else None."""
        self.obs.append(observations)
        m = 2 * sum(self.obs) + 15 * len(self.obs)
        value = 2.0 * final_cost / m if m else float("nan")
        self.history.append((int(t_ns), value))
        self.values.append(value)
        med = math.nan if any(math.isnan(v) for v in self.values) else median(self.values)  # as np.median
        if len(self.values) == RUN and med > LIMIT and not self.alarmed:
            self.alarmed = True
            return (f"the window's normalized cost (median of the last {RUN} keyframes) is {med:.1f} > {LIMIT:g}: "
                    "the estimate no longer fits its measurements at their noise (time offset, noise settings, "
                    "wrong data?)")
        if self.alarmed and med < LIMIT / 2:
            self.alarmed = False
        return None
