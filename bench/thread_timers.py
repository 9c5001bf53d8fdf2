"""Thread-CPU timers patched onto functions, for the benches that split a run's CPU by part
(reobserve_bench.timed_parts, run_budget)."""

from __future__ import annotations

import time


def patch_timer(owner, attr: str, acc: dict, key: str):
    """Replaces owner.attr by a wrapper that adds its thread CPU time to acc[key]; returns the original."""
    f = getattr(owner, attr)

    def g(*a, **k):
        t0 = time.thread_time()
        try:
            return f(*a, **k)
        finally:
            acc[key] += time.thread_time() - t0

    setattr(owner, attr, g)
    return f
