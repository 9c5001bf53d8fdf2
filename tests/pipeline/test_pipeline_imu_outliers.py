"""An implausible IMU sample (one 300 m/s^2 accelerometer or 30 rad/s gyro sample) is flagged with an event
and replaced by the mean of its neighbours instead of taking the estimate with it (docs/pipeline.md, IMU
outliers); real streams, the MH_04 landing included, are left untouched."""

from __future__ import annotations

import json

import numpy as np
import pytest
from previo.cli import main
from previo.datasets import ImuData, read_euroc_imu
from previo.pipeline import open_dataset, run_dataset
from previo.pipeline.imu_screen import HALF_WINDOW, _local_median, screen_imu

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml


@pytest.mark.parametrize("name", ["imu/V1_02_medium_imu0.csv", "imu/MH_04_difficult_imu0.csv",
                                  "euroc/V1_01_easy/mav0/imu0/data.csv"])
def test_real_streams_have_no_outliers(shared_data, name):
    imu = read_euroc_imu(shared_data / name)
    out, events = screen_imu(imu)
    assert events == [] and out is imu


def test_local_median_is_scipys_median_filter():
    """The numpy running median (edge-padded) gives scipy.ndimage.median_filter's values exactly, at the
    ends, on ties and around a spike."""
    from scipy.ndimage import median_filter

    rng = np.random.default_rng(0)
    for n in (2 * HALF_WINDOW + 1, 2 * HALF_WINDOW + 2, 300):
        x = rng.normal(size=(n, 3))
        x[::4] = 0.5
        x[n // 2, 1] = 300.0
        assert np.array_equal(_local_median(x), median_filter(x, size=(2 * HALF_WINDOW + 1, 1), mode="nearest"))


def _ate_cm(run_dir, tmp_path, gt) -> float:
    assert main(["eval", str(run_dir / "trajectory.txt"), gt, "--window", "5.6", "30", "--json",
                 str(tmp_path / "e.json")]) == 0
    return json.loads((tmp_path / "e.json").read_text())["ate"]["rmse"] * 100


@pytest.mark.parametrize("sensor, value", [("acc", 300.0), ("gyro", 30.0)])
def test_one_bad_sample_is_flagged_and_replaced(shared_data, tmp_path, sensor, value):
    run = open_dataset(shared_data / "eqvio/V1_01_easy_first30s_tracks.csv")
    imu = run.dataset.imu
    k = int(np.searchsorted(imu.t_ns, imu.t_ns[0] + 12_000_000_000))  # 12 s: in flight
    acc, gyro = imu.acc.copy(), imu.gyro.copy()
    (acc if sensor == "acc" else gyro)[k, 0] = value
    run.dataset.imu = ImuData(imu.t_ns, gyro, acc)
    _, s = run_dataset(run, tmp_path / "run")
    events = [e for e in s["events"] if e["kind"] == "imu_outlier"]
    assert [e["t_ns"] for e in events] == [int(imu.t_ns[k])]
    assert "replaced by their mean" in events[0]["message"]
    assert "implausible sample(s) replaced" in (tmp_path / "run/log.txt").read_text()
    # the clean run's ATE is 1.04 cm (tests/pipeline/test_pipeline_accuracy.py); with the sample kept it
    # was 2.2 m (acc) and 14 cm (gyro)
    assert _ate_cm(tmp_path / "run", tmp_path, str(shared_data / "groundtruth/V1_01_easy.csv")) < 1.3


def test_short_imu_dropouts_are_bridged_not_reset(shared_data, tmp_path):
    """60 ms IMU dropouts every 2 s: bridged by interpolation (15 imu_bridged events, no re-initialization).
    Measured on this file: ATE RMSE 6.3 cm bridged, 42.8 cm with 15 re-initializations when each dropout
    re-initialized (max_imu_gap_s 0.05, the former default), 85 s instead of 17 s."""
    from previo.eval import ate, load_trajectory

    run = open_dataset(shared_data / "eqvio/V1_01_easy_first30s_tracks.csv")
    imu = run.dataset.imu
    rel = (imu.t_ns - imu.t_ns[0]) * 1e-9
    keep = ~((rel % 2.0 > 1.0) & (rel % 2.0 < 1.06))
    run.dataset.imu = ImuData(imu.t_ns[keep], imu.gyro[keep], imu.acc[keep])
    _, s = run_dataset(run, tmp_path)
    assert s["reinitializations"] == 0 and s["frames"]["posed"] == 601
    assert sum(e["kind"] == "imu_bridged" for e in s["events"]) == 15
    e = ate(load_trajectory(tmp_path / "trajectory.txt"), load_trajectory(shared_data / "groundtruth/V1_01_easy.csv"))
    assert e.rmse < 0.08
