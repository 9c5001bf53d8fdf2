"""The consistency monitor (docs/pipeline.md, Consistency) warns when the estimate stops fitting its
measurements and stays quiet when it fits. Measured on the V1_01 track file, the window's normalized cost:
median 1.2 (max 3.2) clean, 4.4 with a 50 ms camera-IMU time offset, 5.7 with pixel_sigma 10x too small."""

from __future__ import annotations

import pytest
from previo.datasets import ImuData
from previo.pipeline import PipelineConfig, open_dataset, run_dataset

TRACKS = "eqvio/V1_01_easy_first30s_tracks.csv"


def _inconsistent(s) -> list:
    return [e for e in s["events"] if e["kind"] == "inconsistent"]


def test_clean_run_raises_no_alarm(shared_data, tmp_path):
    _, s = run_dataset(shared_data / TRACKS, tmp_path)
    assert _inconsistent(s) == []


@pytest.mark.parametrize("fault", ["time offset 50 ms", "pixel_sigma 0.05"])
def test_misfit_is_reported(shared_data, tmp_path, fault):
    run = open_dataset(shared_data / TRACKS)
    cfg = PipelineConfig()
    if fault.startswith("time"):
        imu = run.dataset.imu
        run.dataset.imu = ImuData(imu.t_ns + 50_000_000, imu.gyro, imu.acc)
    else:
        cfg.backend.pixel_sigma = 0.05
    _, s = run_dataset(run, tmp_path, cfg)
    events = _inconsistent(s)
    assert len(events) >= 1 and "no longer fits its measurements" in events[0]["message"]
    assert "inconsistent: " in (tmp_path / "log.txt").read_text()
