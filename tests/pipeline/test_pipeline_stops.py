"""Every way a run can stop writes a valid run directory: the poses so far, log.txt, and run.json naming
the cause (docs/pipeline.md, Stopping). Signals are sent to a real `previo run` subprocess."""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from previo import ImuParams
from previo.cli import main
from previo.pipeline import open_dataset, run_dataset

TRACKS = "eqvio/V1_01_easy_first30s_tracks.csv"
RUN_FILES = ("trajectory.txt", "trajectory_causal.txt", "keyframes.txt", "states.csv", "frames.csv", "timing.csv",
             "config.yaml", "log.txt", "run.json")


def _valid_run_dir(out) -> dict:
    """run.json of a complete run directory whose trajectory, frames.csv and counts agree."""
    for name in RUN_FILES:
        assert os.path.exists(os.path.join(out, name)), name
    read = lambda name: pathlib.Path(out, name).read_text(encoding="utf-8")
    info = json.loads(read("run.json"))
    traj = [line.split() for line in read("trajectory.txt").splitlines() if not line.startswith("#")]
    frames = read("frames.csv").splitlines()[1:]
    assert len(traj) == len(frames) == info["frames"]["posed"]
    assert np.isfinite(np.array(traj, float)).all()
    return info


@pytest.mark.slow
@pytest.mark.parametrize("sig, cause", [(signal.SIGINT, "interrupted (SIGINT, Ctrl-C)"),
                                        (signal.SIGTERM, "terminated (SIGTERM)")])
def test_signal_mid_run_stops_and_writes_the_run(shared_data, tmp_path, sig, cause):
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "previo.cli", "run", str(shared_data / TRACKS), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    for line in proc.stdout:  # the log is echoed: wait until the estimator runs, then signal it
        if "initialized" in line:
            break
    time.sleep(0.3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert f"stopped early: {cause}" in err and "Traceback" not in err
    info = _valid_run_dir(out)
    assert info["status"] == "stopped" and info["stopped"] == cause
    assert 0 < info["frames"]["posed"] < 601  # the poses so far: some, not all 601 frames
    assert info["events"][-1]["kind"] == "stopped"
    assert cause in (out / "log.txt").read_text()


def test_start_beyond_the_data(shared_data, tmp_path, capsys):
    cfg = tmp_path / "late.yaml"
    cfg.write_text("input: {start_s: 100}\n")
    assert main(["run", str(shared_data / TRACKS), "--out", str(tmp_path / "run"), "--config", str(cfg)]) == 1
    info = _valid_run_dir(tmp_path / "run")
    assert info["stopped"] == ("no frame to process: input.start_s = 100 s, input.end_s = 0 s; "
                               "the camera stream spans 30.000 s")
    assert info["stopped"] in capsys.readouterr().err


def test_empty_camera_list(shared_data, tmp_path):
    import shutil

    src = tmp_path / "ds"
    shutil.copytree(shared_data / "euroc/V1_01_easy", src)
    cam = src / "mav0/cam0/data.csv"
    cam.write_text(cam.read_text().splitlines()[0] + "\n")  # the header only
    _, s = run_dataset(src, tmp_path / "run")
    assert s["stopped"].endswith("the camera stream has no frames")
    _valid_run_dir(tmp_path / "run")


def test_zero_imu_noise_through_the_api_stops_with_the_cause(shared_data, tmp_path):
    """Readers reject a zero noise density; given directly to the API, the back-end's error stops the run."""
    run = open_dataset(shared_data / TRACKS)
    run.imu_params = ImuParams(0.0, 0.0, 0.0, 0.0)
    _, s = run_dataset(run, tmp_path)
    assert s["status"] == "stopped" and "back-end failed" in s["stopped"]
    _valid_run_dir(tmp_path)


def test_error_during_initialization(shared_data, tmp_path, monkeypatch):
    from previo.pipeline import runner

    def broken(*args, **kwargs):
        raise np.linalg.LinAlgError("simulated failure in the initializer")

    monkeypatch.setattr(runner, "standstill_init", broken)
    _, s = run_dataset(shared_data / TRACKS, tmp_path)
    assert "LinAlgError: simulated failure in the initializer" in s["stopped"]
    assert "Traceback" in (tmp_path / "log.txt").read_text()
    assert _valid_run_dir(tmp_path)["frames"]["posed"] == 0


def test_never_initialized_says_so(shared_data, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("tracking: {min_features: 100000}\n")  # no frame has that many features
    _, s = run_dataset(shared_data / TRACKS, tmp_path / "run", str(cfg))
    assert s["stopped"] == "no frame posed: the estimator did not initialize in 601 frames (log.txt has the attempts)"
    _valid_run_dir(tmp_path / "run")


def test_reader_warnings_reach_the_log_and_run_json(shared_data, tmp_path, capsys):
    import shutil

    src = tmp_path / "ds"
    shutil.copytree(shared_data / "euroc/V1_01_easy", src)
    imu = src / "mav0/imu0/data.csv"
    lines = imu.read_text().splitlines()
    imu.write_text("\n".join(lines[:100] + [lines[99]] + lines[100:]) + "\n")  # one exact duplicate row
    assert main(["run", str(src), "--out", str(tmp_path / "run")]) == 0
    info = json.loads((tmp_path / "run/run.json").read_text())
    assert len(info["warnings"]) == 1 and "dropped 1 exact duplicate IMU row(s), first at line 101" in info["warnings"][0]
    assert "warning: " + info["warnings"][0] in (tmp_path / "run/log.txt").read_text()
    assert "warning: " + info["warnings"][0] in capsys.readouterr().out  # echoed with the log, once


def test_quiet_silences_the_read_and_write_progress_bars(shared_data, tmp_path, capsys, monkeypatch):
    from previo.datasets import csvio

    monkeypatch.setattr(csvio, "PROGRESS_BYTES", 0)  # every file counts as large
    cfg = tmp_path / "c.yaml"
    cfg.write_text("input: {end_s: 1.0}\n")
    assert main(["run", str(shared_data / "euroc/V1_01_easy"), "--out", str(tmp_path / "run"), "--config", str(cfg),
                 "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "reading" not in captured.err and "writing" not in captured.err, captured.err
