"""A camera stream much shorter than the IMU's (the shared V1_01 folder: 20 frames, 0.95 s, against 145.6 s of
IMU) is flagged by `previo info` and by `previo run` (log line, stderr, run.json event); matching streams
are not (previo.datasets.coverage)."""

import json

import numpy as np
from previo.cli import main
from previo.datasets import Dataset, ImuData
from previo.datasets.coverage import span_mismatch
from previo.datasets.tracks import Tracks

WARNING = "camera and IMU spans differ: camera 0.950 s (20 frames), IMU 145.595 s, overlapping 0.950 s (0.7% of the longer)"


def test_info_flags_the_short_camera_stream(shared_data, capsys):
    assert main(["info", str(shared_data / "euroc" / "V1_01_easy")]) == 0
    assert f"warning: {WARNING}" in capsys.readouterr().out
    assert main(["info", str(shared_data / "eqvio" / "V1_01_easy_first30s_tracks.csv")]) == 0  # 30 s and 30 s
    assert "warning" not in capsys.readouterr().out


def test_run_logs_and_records_it(shared_data, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(shared_data / "euroc" / "V1_01_easy"), "--out", str(out), "--quiet"]) == 0
    assert f"previo run: warning: {WARNING}" in capsys.readouterr().err
    assert f"warning: {WARNING}" in (out / "log.txt").read_text()
    events = json.loads((out / "run.json").read_text())["events"]
    assert next(e for e in events if e["kind"] == "stream_spans")["message"].startswith(WARNING)


def _dataset(imu_s, cam_s):
    imu_t = np.arange(int(imu_s[0] * 200), int(imu_s[1] * 200) + 1, dtype=np.int64) * 5_000_000
    cam_t = np.arange(int(cam_s[0] * 20), int(cam_s[1] * 20) + 1, dtype=np.int64) * 50_000_000
    z = np.zeros((0, 2))
    tracks = Tracks(cam_t, np.zeros(0, np.int64), np.zeros(0, np.int64), z, z)
    return Dataset("x", ImuData(imu_t, np.zeros((len(imu_t), 3)), np.zeros((len(imu_t), 3))), tracks=tracks)


def test_span_rule():
    assert span_mismatch(_dataset((0, 30), (0.5, 29.5))) is None
    assert span_mismatch(_dataset((0, 30), (0, 16))) is None  # overlap 53% of the longer
    assert "overlapping 14.000 s (46.7% of the longer)" in span_mismatch(_dataset((0, 30), (0, 14)))
    assert "overlapping 0.000 s (0.0% of the longer)" in span_mismatch(_dataset((0, 10), (20, 30)))  # disjoint
