"""The consistency monitor (docs/pipeline.md, Consistency) warns when the estimate stops fitting its
measurements and stays quiet when it fits. Measured on the V1_01 track file, the window's normalized cost:
median 1.2 (max 3.2) clean, 4.4 with a 50 ms camera-IMU time offset, 5.7 with pixel_sigma 10x too small."""

from __future__ import annotations

import pytest
from previo.datasets import ImuData
from previo.pipeline import PipelineConfig, open_dataset, run_dataset

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml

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


@pytest.mark.parametrize("offset_ms", [0, 50, -30])
def test_time_offset_is_detected(shared_data, tmp_path, offset_ms):
    """The gyro's rotation rate against the tracks' (previo.pipeline.time_offset) finds a shift of the IMU
    stamps; measured: 0, +50, -30 ms found exactly on this file, a 7 ms shift found as 16 ms (flat peak)."""
    run = open_dataset(shared_data / TRACKS)
    imu = run.dataset.imu
    run.dataset.imu = ImuData(imu.t_ns + offset_ms * 1_000_000, imu.gyro, imu.acc)
    cfg = PipelineConfig()
    cfg.input.end_s = 1.0 if offset_ms == 0 else cfg.input.end_s  # the check reads the whole track file
    _, s = run_dataset(run, tmp_path, cfg)
    log = (tmp_path / "log.txt").read_text()
    assert f"camera frames match the IMU at {offset_ms:+d} ms" in log
    events = [e for e in s["events"] if e["kind"] == "time_offset"]
    assert len(events) == (offset_ms != 0)
