"""Errors and warnings of the dataset readers: every message names the file, and the line and field
when there is one, so that `previo info` and the tests can point at the bad byte."""

from __future__ import annotations

import os
import reprlib


class DatasetError(ValueError):
    """Bad or missing input. Attributes path, line (1-based, or None), field (column name, or None)."""

    def __init__(self, path, message: str, line: int | None = None, field: str | None = None):
        self.path = os.fspath(path)
        self.line = line
        self.field = field
        where = self.path + (f":{line}" if line is not None else "")
        what = f" field '{field}'" if field is not None else ""
        super().__init__(f"{where}:{what} {message}")


class DatasetWarning(UserWarning):
    """A documented repair was applied (e.g. an exact duplicate IMU row was dropped)."""


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother = 3, 60, 60


def short_repr(value, limit: int = 80) -> str:
    """repr(value) cut to about `limit` characters, in time bounded by the cut (reprlib: nested lists to
    depth 3, a few items each), so a YAML alias bomb or a huge value cannot blow up an error message."""
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."
