"""TrackStream (datasets/tracks.py): a track file read frame by frame gives the frames of the whole-file
reader (read_tracks), and bad rows are named by file and line as that reader names them."""

from __future__ import annotations

import numpy as np
import pytest

from previo.datasets import load_euroc, write_euroc
from previo.datasets.errors import DatasetError
from previo.datasets.tracks import TrackStream, read_tracks
from previo.sim import scenario, simulate


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("stream")
    write_euroc(simulate(scenario("euroc-like", 0, 2.0)), out)
    return out / "mav0"


def _copy_tracks(folder, tmp_path, edit) -> tuple[str, np.ndarray]:
    """The folder's track file with its data lines edited (edit(lines) -> lines), and the frame list."""
    lines = (folder / "tracks0" / "data.csv").read_text().splitlines()
    path = tmp_path / "data.csv"
    path.write_text("\n".join([lines[0], *edit(lines[1:])]) + "\n")
    return str(path), load_euroc(folder.parent).frames.t_ns


def _same(a, b) -> bool:
    return (a.index == b.index and a.t_ns == b.t_ns and np.array_equal(a.ids, b.ids)
            and all(np.array_equal(x, y, equal_nan=True) for x, y in ((a.xn, b.xn), (a.uv, b.uv), (a.bearings, b.bearings))))


def test_the_stream_gives_the_frames_of_the_whole_file_reader(folder, tmp_path, monkeypatch):
    """Chunks of 7 rows (frames straddle them), a frame without rows, going back to an earlier frame."""
    path, frame_t = _copy_tracks(folder, tmp_path, lambda rows: [r for r in rows if r.split(",")[1] != "5"])
    whole = read_tracks(path, frame_t)
    monkeypatch.setattr(TrackStream, "chunk_rows", 7)
    stream = TrackStream(path, frame_t)
    assert stream.num_frames == whole.num_frames > 20 and whole[5].ids.size == 0
    frames = list(stream)
    assert len(frames) == whole.num_frames and all(_same(a, b) for a, b in zip(whole, frames))
    assert _same(stream[3], whole[3]) and _same(stream[-1], whole[-1])  # random access: re-read from the start


@pytest.mark.parametrize("column, value, field", [(7, "0.5", "b_x"), (5, "abc", "x_n"), (2, "7", "track_id")])
def test_a_bad_row_is_named_by_file_and_line_as_the_whole_file_reader_names_it(folder, tmp_path, monkeypatch, column,
                                                                                value, field):
    """A row near the end made bad (bearing norm, a non-number, a track twice in its frame): the stream
    yields the frames before it, then raises the whole-file reader's error (file, line, field)."""
    def edit(rows):
        k = len(rows) - 10
        cells = rows[k].split(",")
        # track_id: the row before's track (the same frame) observed twice
        cells[column] = rows[k - 1].split(",")[2] if field == "track_id" else value
        rows[k] = ",".join(cells)
        return rows

    path, frame_t = _copy_tracks(folder, tmp_path, edit)
    with pytest.raises(DatasetError) as whole:
        read_tracks(path, frame_t)
    monkeypatch.setattr(TrackStream, "chunk_rows", 50)
    seen = []
    with pytest.raises(DatasetError) as streamed:
        for f in TrackStream(path, frame_t):
            seen.append(f.index)
    assert str(streamed.value) == str(whole.value)
    assert streamed.value.path == path and streamed.value.field == field and streamed.value.line is not None
    assert len(seen) > 10  # the frames before the bad row came first


def test_rows_out_of_frame_order_are_named(folder, tmp_path):
    """The stream needs the file's order (sorted by frame); a row of an earlier frame later is named."""
    def edit(rows):
        rows.insert(len(rows) - 5, rows[0])  # a row of frame 0 near the end
        return rows

    path, frame_t = _copy_tracks(folder, tmp_path, edit)
    n = len((tmp_path / "data.csv").read_text().splitlines())
    with pytest.raises(DatasetError, match=r"rows not sorted by frame") as e:
        list(TrackStream(path, frame_t))
    assert e.value.line == n - 5 and e.value.field == "frame"


def test_a_streaming_open_leaves_the_simulated_truth_unread(folder):
    """load_euroc(streaming=True), what `previo run` opens: tracks streamed, ground truth and landmarks
    (27 MB for the hour, used by no run) not read; the whole open reads both."""
    streamed, whole = load_euroc(folder.parent, streaming=True), load_euroc(folder.parent)
    assert isinstance(streamed.tracks, TrackStream) and streamed.ground_truth is None and streamed.landmarks is None
    assert whole.ground_truth is not None and whole.landmarks is not None and len(whole.landmarks.track_id) > 10
