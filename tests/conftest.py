"""Shared fixtures. Real data lives in ../shared/data beside the checkout (never in the repository);
PREVIO_SHARED_DATA overrides the location."""

from __future__ import annotations

import os
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]


def shared_data_dir() -> pathlib.Path:
    return pathlib.Path(os.environ.get("PREVIO_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> pathlib.Path:
    path = shared_data_dir()
    if not (path / "README.md").exists():
        pytest.fail(f"real data not found at {path}: place ../shared/data beside the checkout "
                    "or set PREVIO_SHARED_DATA")
    return path
