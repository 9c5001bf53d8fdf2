"""A short simulated dataset (`previo sim`, feature tracks, no images) and its run, made once per session."""

from __future__ import annotations

import pytest
from previo.cli import main


@pytest.fixture(scope="session")
def sim_dataset(tmp_path_factory) -> str:
    """6 s of the standstill-start scenario as a EuRoC folder with its tracks0 feature-track file."""
    out = tmp_path_factory.mktemp("sim") / "data"
    assert main(["sim", "standstill-start", "--duration", "6", "--out", str(out), "--quiet"]) == 0
    return str(out)
