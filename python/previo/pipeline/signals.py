"""Ctrl-C (SIGINT) and SIGTERM during a run: the run loop stops between two frames and the run directory is
written with the poses so far and the cause (docs/pipeline.md, Stopping). A second signal of the same kind
while the run is being written acts as usual (KeyboardInterrupt / termination)."""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager


class StopRequest:
    """Set by a signal handler; the loop reads `reason` (None: keep going) between frames."""

    def __init__(self):
        self.reason: str | None = None


_NAMES = {signal.SIGINT: "interrupted (SIGINT, Ctrl-C)", signal.SIGTERM: "terminated (SIGTERM)"}


@contextmanager
def stop_on_signals():
    """Yields a StopRequest set by SIGINT / SIGTERM while the block runs (main thread only; elsewhere the
    signals keep their handlers and the request stays unset)."""
    req = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield req
        return
    previous = {}

    def handler(signum, frame):
        req.reason = _NAMES[signum]
        signal.signal(signum, previous[signum])  # a second one acts as usual

    for s in _NAMES:
        previous[s] = signal.signal(s, handler)
    try:
        yield req
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
