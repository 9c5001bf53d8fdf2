"""Feature tracks in memory (`Tracks`, `FrameObservations`, `Landmarks`) and previo's feature-track file.

Track file (`mav0/tracks0/data.csv`, format in docs/datasets.md), one row per observation, sorted by frame
then track id:

    #timestamp [ns],frame,track_id,u [px],v [px],x_n,y_n,b_x,b_y,b_z,outlier

u, v: distorted pixel coordinates (empty when unknown, e.g. bearings-only data); x_n, y_n: normalized
undistorted coordinates (X/Z, Y/Z in the camera frame; empty when the bearing points backwards, b_z <= 0);
b: the unit bearing in the camera frame (always given); outlier: 1 if the simulator made this observation
a gross outlier, 0 if not, empty when unknown (real data). A track id names one continuous track (a point
re-detected after a track was lost gets a new id, as with a real tracker).

Simulated truth of the tracked points (`mav0/tracks0/landmarks.csv`): `#track_id,point_id,x [m],y [m],z [m]`,
the world position of each track's point (point_id: the physical point; several tracks may share one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo.datasets.csvio import read_table, row_chunks, write_table
from previo.datasets.errors import DatasetError

TRACK_FIELDS = ["timestamp", "frame", "track_id", "u", "v", "x_n", "y_n", "b_x", "b_y", "b_z", "outlier"]
TRACK_HEADER = "timestamp [ns],frame,track_id,u [px],v [px],x_n,y_n,b_x,b_y,b_z,outlier"
LANDMARK_FIELDS = ["track_id", "point_id", "x", "y", "z"]
LANDMARK_HEADER = "track_id,point_id,x [m],y [m],z [m]"


@dataclass
class FrameObservations:
    """The observations of one frame: track ids (K,), normalized undistorted xn (K,2) (NaN for a bearing
    pointing backwards), pixels uv (K,2) (NaN when unknown), unit bearings (K,3) in the camera frame."""

    index: int
    t_ns: int
    ids: np.ndarray
    xn: np.ndarray
    uv: np.ndarray
    bearings: np.ndarray


@dataclass
class Tracks:
    """frame_t_ns (F,) frame stamps; per observation (M,): frame index, track_id, xn (M,2) normalized
    undistorted coordinates, uv (M,2) pixels (NaN when unknown), outlier (M,) bool or None when unknown,
    bearing (M,3) unit vectors in the camera frame (computed from xn when not given; where given, xn is NaN
    for b_z <= 0). Observations are kept sorted by (frame, id)."""

    frame_t_ns: np.ndarray
    frame: np.ndarray
    track_id: np.ndarray
    xn: np.ndarray
    uv: np.ndarray = None  # type: ignore[assignment]  # None: unknown, stored as NaN
    outlier: np.ndarray | None = None
    bearing: np.ndarray = None  # type: ignore[assignment]  # None: computed from xn

    def __post_init__(self):
        self.frame_t_ns = np.asarray(self.frame_t_ns, dtype=np.int64)
        self.frame = np.asarray(self.frame, dtype=np.int64)
        self.track_id = np.asarray(self.track_id, dtype=np.int64)
        self.xn = np.asarray(self.xn, dtype=float).reshape(-1, 2)
        m = self.frame.shape[0]
        self.uv = np.full((m, 2), np.nan) if self.uv is None else np.asarray(self.uv, dtype=float).reshape(-1, 2)
        if self.outlier is not None:
            self.outlier = np.asarray(self.outlier, dtype=bool)
        if self.bearing is None:
            if not np.all(np.isfinite(self.xn)):
                raise ValueError("Tracks: xn must be finite when no bearings are given")
            b = np.hstack([self.xn, np.ones((m, 1))])
            self.bearing = b / np.linalg.norm(b, axis=1, keepdims=True)
        else:
            self.bearing = np.asarray(self.bearing, dtype=float).reshape(-1, 3)
        if not (self.track_id.shape[0] == self.xn.shape[0] == self.uv.shape[0] == self.bearing.shape[0] == m) or (
                self.outlier is not None and self.outlier.shape[0] != m):
            raise ValueError("Tracks: frame, track_id, xn, uv, outlier need one row per observation")
        if m and (self.frame.min() < 0 or self.frame.max() >= self.frame_t_ns.shape[0]):
            raise ValueError("Tracks: frame index outside the frame list")
        df, di = np.diff(self.frame), np.diff(self.track_id)
        if not np.all((df > 0) | ((df == 0) & (di > 0))):
            order = np.lexsort((self.track_id, self.frame))
            self.frame, self.track_id, self.xn, self.uv, self.bearing = (
                self.frame[order], self.track_id[order], self.xn[order], self.uv[order], self.bearing[order])
            if self.outlier is not None:
                self.outlier = self.outlier[order]
        self._starts = np.searchsorted(self.frame, np.arange(self.frame_t_ns.shape[0] + 1))

    @property
    def num_frames(self) -> int:
        return int(self.frame_t_ns.shape[0])

    @property
    def num_observations(self) -> int:
        return int(self.frame.shape[0])

    @property
    def num_tracks(self) -> int:
        return int(np.unique(self.track_id).shape[0])

    def __len__(self) -> int:
        return self.num_frames

    def __getitem__(self, i: int) -> FrameObservations:
        if not -self.num_frames <= i < self.num_frames:
            raise IndexError(f"frame {i} out of range ({self.num_frames} frames)")
        i %= self.num_frames
        a, b = self._starts[i], self._starts[i + 1]
        return FrameObservations(i, int(self.frame_t_ns[i]), self.track_id[a:b], self.xn[a:b], self.uv[a:b],
                                 self.bearing[a:b])

    def __iter__(self):
        return (self[i] for i in range(self.num_frames))

    def observations_per_frame(self) -> np.ndarray:
        """Number of observations in each frame (F,)."""
        return np.diff(self._starts)

    def track_lengths(self) -> np.ndarray:
        """Number of observations of each track (sorted by track id)."""
        return np.unique(self.track_id, return_counts=True)[1]


@dataclass
class Landmarks:
    """Simulated truth: for each track id its physical point id and world position p_W (T, 3)."""

    track_id: np.ndarray
    point_id: np.ndarray
    p_W: np.ndarray

    def __post_init__(self):
        self.track_id = np.asarray(self.track_id, dtype=np.int64)
        self.point_id = np.asarray(self.point_id, dtype=np.int64)
        self.p_W = np.asarray(self.p_W, dtype=float).reshape(-1, 3)

    def position(self, track_id) -> np.ndarray:
        """World positions (K,3) of the given track ids (KeyError if one is unknown)."""
        order = np.argsort(self.track_id)
        ids = np.atleast_1d(np.asarray(track_id, dtype=np.int64))
        k = np.searchsorted(self.track_id[order], ids)
        k = np.clip(k, 0, len(order) - 1)
        if len(order) == 0 or np.any(self.track_id[order][k] != ids):
            raise KeyError(f"unknown track ids in {ids[:5]}...")
        return self.p_W[order][k]


def write_tracks(path, tracks: Tracks) -> None:
    out = np.full((tracks.num_observations,), np.nan) if tracks.outlier is None else tracks.outlier.astype(float)
    vals = np.column_stack([tracks.frame, tracks.track_id, tracks.uv, tracks.xn, tracks.bearing, out])
    t = tracks.frame_t_ns[tracks.frame]
    write_table(path, TRACK_HEADER, t, vals, blank_nan=True, int_cols=(0, 1, 9))


def _check_rows(path, t, x, lines):
    """The per-row checks of a track file's rows (t, values, line numbers from read_table): integer frame
    and track ids, unit bearings, a normalized coordinate for every forward bearing."""
    for j, name in ((0, "frame"), (1, "track_id")):
        col = x[:, j]
        bad = np.isnan(col) | (col != np.round(col)) | (col < 0)
        if bad.any():
            i = int(np.argmax(bad))
            raise DatasetError(path, f"must be a non-negative integer, got {col[i]}", line=int(lines[i]), field=name)
    b = x[:, 6:9]
    for j, name in ((6, "b_x"), (7, "b_y"), (8, "b_z")):
        bad = np.isnan(x[:, j])
        if bad.any():
            raise DatasetError(path, "missing bearing component", line=int(lines[int(np.argmax(bad))]), field=name)
    nb = np.linalg.norm(b, axis=1)
    bad = np.abs(nb - 1) > 1e-6
    if bad.any():
        i = int(np.argmax(bad))
        raise DatasetError(path, f"bearing norm {nb[i]:.6g} is not 1", line=int(lines[i]), field="b_x")
    for j, name in ((4, "x_n"), (5, "y_n")):
        bad = np.isnan(x[:, j]) & (b[:, 2] > 0)
        if bad.any():
            raise DatasetError(path, "missing normalized coordinate of a forward bearing",
                               line=int(lines[int(np.argmax(bad))]), field=name)


def _check_frames(path, t, frame, tid, lines, frame_t_ns):
    """Rows against the frame list: a frame index inside it, its stamp, no track twice in one frame."""
    if frame.size and frame.max() >= frame_t_ns.shape[0]:
        i = int(np.argmax(frame >= frame_t_ns.shape[0]))
        raise DatasetError(path, f"frame {frame[i]} beyond the {frame_t_ns.shape[0]} frames", line=int(lines[i]), field="frame")
    mism = frame_t_ns[frame] != t if frame.size else np.zeros(0, bool)
    if mism.any():
        i = int(np.argmax(mism))
        raise DatasetError(path, f"timestamp {t[i]} differs from frame {frame[i]}'s stamp {frame_t_ns[frame[i]]}",
                           line=int(lines[i]), field="timestamp")
    order = np.lexsort((tid, frame))
    dup = (np.diff(frame[order]) == 0) & (np.diff(tid[order]) == 0)
    if dup.any():
        i = int(order[np.argmax(dup) + 1])
        raise DatasetError(path, f"track {int(tid[i])} observed twice in frame {frame[i]}", line=int(lines[i]), field="track_id")


def read_tracks(path, frame_t_ns=None) -> Tracks:
    """Reads a track file. frame_t_ns: the full frame list (e.g. from cam0/data.csv); each row's timestamp
    must equal frame_t_ns[frame]. Without it, the frames are the distinct stamps of the file (frames
    without observations are then unknown)."""
    t, x, lines = read_table(path, TRACK_FIELDS, optional_from=3, allow_empty=frame_t_ns is not None)
    _check_rows(path, t, x, lines)
    frame = x[:, 0].astype(np.int64)
    tid = x[:, 1]
    b = x[:, 6:9]
    if frame_t_ns is None:
        if np.any(np.diff(frame) < 0):
            i = int(np.argmax(np.diff(frame) < 0)) + 1
            raise DatasetError(path, "frames must be in increasing order", line=int(lines[i]), field="frame")
        starts = np.r_[True, np.diff(frame) != 0]
        if len(np.unique(frame[starts])) != starts.sum():
            raise DatasetError(path, "rows of one frame must be contiguous", field="frame")
        present = frame[starts]  # increasing and distinct: frames 0..n-1 all present iff present[k] == k
        gap = np.flatnonzero(present != np.arange(len(present)))
        if gap.size:  # (checked without allocating by the index's value: a frame index of 3e8 is one row)
            k = int(gap[0])
            raise DatasetError(path, f"frames {k}..{int(present[k]) - 1} have no rows: pass frame_t_ns "
                               "(cam0/data.csv) to read this file", field="frame")
        frame_t_ns = t[starts]
    frame_t_ns = np.asarray(frame_t_ns, dtype=np.int64)
    _check_frames(path, t, frame, tid, lines, frame_t_ns)
    out = x[:, 9]
    outlier = None if np.isnan(out).any() else out.astype(bool)
    return Tracks(frame_t_ns, frame, tid.astype(np.int64), x[:, 4:6], x[:, 2:4], outlier, b)


class TrackStream:
    """A track file read frame by frame as it is used (`previo run` on long recordings: memory bounded by
    one chunk of rows, the first frame after one chunk): frames i = 0..F-1 of the frame list frame_t_ns
    (cam0/data.csv), each a FrameObservations, in order; going back re-reads the file from its start.
    The rows are checked as read_tracks checks them, with the same messages naming the file and line,
    and must be sorted by frame (the file's format): a bad row stops the iteration where it is met. The
    observations' outlier flags are not kept."""

    chunk_rows = 20_000  # rows parsed at a time (~100 frames of 200 observations; ~10 MB while parsed)

    def __init__(self, path, frame_t_ns):
        self.path = path
        self.frame_t_ns = np.asarray(frame_t_ns, dtype=np.int64)
        self._cursor = None  # (next frame index, its generator)
        self._last: FrameObservations | None = None

    @property
    def num_frames(self) -> int:
        return int(self.frame_t_ns.shape[0])

    def __len__(self) -> int:
        return self.num_frames

    def __iter__(self):
        return (self[i] for i in range(self.num_frames))

    def __getitem__(self, i: int) -> FrameObservations:
        if not -self.num_frames <= i < self.num_frames:
            raise IndexError(f"frame {i} out of range ({self.num_frames} frames)")
        i %= self.num_frames
        if self._last is not None and self._last.index == i:
            return self._last
        if self._cursor is None or self._cursor[0] > i:
            self._cursor = [0, self._frames()]
        try:
            while self._cursor[0] <= i:
                frame = self._last = next(self._cursor[1])
                self._cursor[0] += 1
        except DatasetError:
            self._cursor = None  # a bad row: met again (and raised again) by the next read past it
            raise
        return frame

    def _frames(self):
        """FrameObservations of frames 0, 1, ... in order (empty where a frame has no rows)."""
        nxt = 0  # the next frame to yield
        held = None  # (t, x, lines) of the last frame of the previous chunk, which may go on
        for t, x, lines in row_chunks(self.path, TRACK_FIELDS, optional_from=3, rows=self.chunk_rows):
            if held is not None:
                t, x, lines = np.concatenate([held[0], t]), np.concatenate([held[1], x]), np.concatenate([held[2], lines])
            _check_rows(self.path, t, x, lines)
            frame = x[:, 0].astype(np.int64)
            back = np.flatnonzero(np.diff(frame) < 0)
            if back.size or (frame.size and frame[0] < nxt):
                i = int(back[0]) + 1 if back.size else 0
                raise DatasetError(self.path, "rows not sorted by frame (a track file's rows are, docs/datasets.md)",
                                   line=int(lines[i]), field="frame")
            done = int(np.searchsorted(frame, frame[-1])) if frame.size else 0  # rows of complete frames
            held = (t[done:], x[done:], lines[done:])
            yield from self._split(t[:done], x[:done], lines[:done], frame[:done], nxt)
            nxt = int(frame[done - 1]) + 1 if done else nxt
        if held is not None:
            frame = held[1][:, 0].astype(np.int64)
            yield from self._split(*held, frame, nxt)
            nxt = int(frame[-1]) + 1 if frame.size else nxt
        for k in range(nxt, self.num_frames):
            yield self._frame(k, np.zeros((0, 10)))

    def _split(self, t, x, lines, frame, first):
        """The frames first..max(frame) of complete rows, checked against the frame list."""
        tid = x[:, 1]
        _check_frames(self.path, t, frame, tid, lines, self.frame_t_ns)
        order = np.lexsort((tid, frame))
        x, frame = x[order], frame[order]
        last = int(frame[-1]) if frame.size else first - 1
        starts = np.searchsorted(frame, np.arange(first, last + 2))
        for k in range(first, last + 1):
            yield self._frame(k, x[starts[k - first]:starts[k - first + 1]])

    def _frame(self, k: int, x: np.ndarray) -> FrameObservations:
        return FrameObservations(k, int(self.frame_t_ns[k]), x[:, 1].astype(np.int64), np.ascontiguousarray(x[:, 4:6]),
                                 np.ascontiguousarray(x[:, 2:4]), np.ascontiguousarray(x[:, 6:9]))


def write_landmarks(path, lm: Landmarks) -> None:
    write_table(path, LANDMARK_HEADER, lm.track_id, np.column_stack([lm.point_id, lm.p_W]), int_cols=(0,))


def read_landmarks(path) -> Landmarks:
    ids, x, _ = read_table(path, LANDMARK_FIELDS, allow_empty=True)
    return Landmarks(ids, x[:, 0].astype(np.int64), x[:, 1:4])
