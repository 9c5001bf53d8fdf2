"""Lookups of integer ids (track and landmark ids) in a sorted index: a searchsorted per call instead of a
dict entry per id or np.intersect1d's concatenation and sort of both arrays (docs/measurements/frontend_speed.md,
the Python-side round)."""

from __future__ import annotations

import numpy as np


def sorted_index(ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the ids sorted, each sorted id's position in ids)."""
    pos = np.argsort(ids, kind="stable")
    return ids[pos], pos


def lookup(index: tuple[np.ndarray, np.ndarray], queries) -> np.ndarray:
    """Position in the indexed ids of each query id, -1 where it is not there."""
    keys, pos = index
    q = np.asarray(queries, np.int64).ravel()
    if len(keys) == 0:
        return np.full(len(q), -1, np.int64)
    at = np.minimum(np.searchsorted(keys, q), len(keys) - 1)
    return np.where(keys[at] == q, pos[at], -1)
