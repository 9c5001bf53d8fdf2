"""`previo run` on a EuRoC folder with feature tracks reads the tracks as it uses them (TrackStream,
docs/pipeline.md, Data flow): the same run as from the whole file; a bad row late in the file stops the run
there with the poses so far and the file and line in run.json; --quiet shows no progress bar; the readers'
warnings reach log.txt and run.json."""

from __future__ import annotations

import json

import pytest
from previo.cli import main
from previo.datasets import csvio, write_euroc
from previo.pipeline import run_dataset
from previo.sim import scenario, simulate


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("streamed")
    write_euroc(simulate(scenario("standstill-start", 0, 6.0)), out)
    return out


def test_the_streamed_run_equals_the_whole_file_run(folder, tmp_path, monkeypatch):
    """The tracks as a TrackStream (chunks of 500 rows) or read whole (open_dataset's Tracks): the same
    trajectory, byte for byte."""
    from previo.datasets import load_euroc
    from previo.datasets.tracks import Tracks, TrackStream
    from previo.pipeline import inputs

    monkeypatch.setattr(TrackStream, "chunk_rows", 500)
    streamed, _ = run_dataset(folder, tmp_path / "a")
    assert isinstance(inputs.open_dataset(folder).dataset.tracks, TrackStream)
    monkeypatch.setattr(inputs, "load_euroc", lambda path, streaming: load_euroc(path))
    assert isinstance(inputs.open_dataset(folder).dataset.tracks, Tracks)
    whole, _ = run_dataset(folder, tmp_path / "b")
    a, b = ((tmp_path / d / "trajectory.txt").read_text() for d in "ab")
    assert len(a.splitlines()) > 100 and a == b and streamed.stopped is None and whole.stopped is None


def test_a_bad_track_row_late_in_the_file_stops_the_run_there(folder, tmp_path, capsys, monkeypatch):
    import shutil

    from previo.datasets.tracks import TrackStream

    monkeypatch.setattr(TrackStream, "chunk_rows", 500)  # the file in many chunks, as a long one is
    src = tmp_path / "ds"
    shutil.copytree(folder, src)
    path = src / "mav0" / "tracks0" / "data.csv"
    lines = path.read_text().splitlines()
    k = int(len(lines) * 0.7)
    cells = lines[k].split(",")
    cells[7] = "0.5"  # bearing b_x: no longer a unit vector
    lines[k] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    assert main(["run", str(src), "--out", str(tmp_path / "run"), "--quiet"]) == 1
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert f"{path}:{k + 1}: field 'b_x' bearing norm" in info["stopped"]
    assert 0.5 * info["frames"]["processed"] < info["frames"]["posed"]  # the poses before it are kept
    assert f"{path}:{k + 1}" in capsys.readouterr().err


def test_quiet_streamed_run_shows_no_bar_and_logs_the_reader_warning(folder, tmp_path, capsys, monkeypatch):
    import shutil

    src = tmp_path / "ds"
    shutil.copytree(folder, src)
    imu = src / "mav0" / "imu0" / "data.csv"
    lines = imu.read_text().splitlines()
    imu.write_text("\n".join(lines[:50] + [lines[49]] + lines[50:]) + "\n")  # one exact duplicate row
    monkeypatch.setattr(csvio, "PROGRESS_BYTES", 0)  # every file counts as large
    assert main(["run", str(src), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "reading" not in err and "writing" not in err, err
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert len(info["warnings"]) == 1 and "dropped 1 exact duplicate IMU row(s), first at line 51" in info["warnings"][0]
    assert "warning: " + info["warnings"][0] in (tmp_path / "run" / "log.txt").read_text()


def test_quiet_sim_shows_no_write_bar(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(csvio, "PROGRESS_BYTES", 0)
    assert main(["sim", "constant-velocity", "--duration", "1", "--out", str(tmp_path / "s"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "writing" not in err, err
