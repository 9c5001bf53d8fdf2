"""TaskStatus: the state of one batch task in its record (result.json) and the results table."""

from __future__ import annotations

from enum import Enum


class TaskStatus(str, Enum):
    """A str, so that records serialize as the value and a status read back from JSON compares equal."""

    OK = "ok"
    STOPPED = "stopped"  # the run stopped early; what it estimated is kept and evaluated
    FAILED = "failed"
    NOT_RUN = "not run"

    def __str__(self) -> str:
        return self.value


FINISHED = (TaskStatus.OK, TaskStatus.STOPPED)  # a rerun skips these; failed and never-finished tasks run again
