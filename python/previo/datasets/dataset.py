"""`Dataset`: the one in-memory form of a recording, real or simulated, that the rest of previo reads."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from previo.datasets.calibration import Calibration
from previo.datasets.frames import Frames
from previo.datasets.imu import ImuData
from previo.datasets.tracks import Landmarks, Tracks, TrackStream
from previo.datasets.trajectory import Trajectory


@dataclass
class Dataset:
    """imu: ImuData; calibration (camera, T_BC, rates, IMU noise) or None; frames (stamps, lazy images) or
    None; tracks (feature tracks) or None; ground_truth or None; landmarks (simulated truth of the tracked
    points) or None; meta: free-form key -> value of the source (e.g. the EqVIO meta rows)."""

    name: str
    imu: ImuData
    calibration: Calibration | None = None
    frames: Frames | None = None
    tracks: Tracks | TrackStream | None = None
    ground_truth: Trajectory | None = None
    landmarks: Landmarks | None = None
    meta: dict = field(default_factory=dict)
    path: str | None = None

    def summary(self) -> str:
        """Streams, rates, durations, gaps and the calibration, as `previo info` prints them."""
        out = [f"dataset: {self.name}" + (f" ({self.path})" if self.path else "")]
        imu = self.imu
        if len(imu):
            gaps = imu.gaps()
            out.append(f"imu: {len(imu)} samples, {imu.rate_hz:.2f} Hz, {imu.duration:.3f} s, "
                       f"t = [{imu.t_ns[0]}, {imu.t_ns[-1]}] ns, {len(gaps)} gap(s)"
                       + (f", longest {max(g for _, g in gaps) * 1e3:.1f} ms at {gaps[0][0]} ns" if gaps else ""))
        else:
            out.append("imu: none")
        if self.frames is not None:
            f = self.frames
            d = np.diff(f.t_ns) * 1e-9
            ngap = int(np.sum(d > 1.5 * np.median(d))) if d.size else 0
            out.append(f"cam0: {len(f)} frames, {f.rate_hz:.2f} Hz, {f.duration:.3f} s, "
                       f"{'images' if f.has_images else 'no images (timestamps only)'}, {ngap} gap(s)")
        if isinstance(self.tracks, TrackStream):
            out.append(f"tracks: streamed from {self.tracks.path} (read during the run)")
        elif self.tracks is not None:
            t = self.tracks
            lens = t.track_lengths()
            per = t.observations_per_frame()
            out.append(f"tracks: {t.num_observations} observations of {t.num_tracks} tracks in {t.num_frames} frames "
                       f"({per.mean() if per.size else 0:.1f} per frame, median track length "
                       f"{np.median(lens) if lens.size else 0:.0f})"
                       + (f", {int(t.outlier.sum())} marked outliers" if t.outlier is not None else ""))
        if self.ground_truth is not None:
            g = self.ground_truth
            d = np.diff(g.t_ns)
            ngap = int(np.sum(d > 1.5 * np.median(d))) if d.size else 0
            out.append(f"ground truth: {len(g)} states, {1e9 / np.median(d) if d.size else float('nan'):.2f} Hz, "
                       f"{g.duration:.3f} s, {ngap} gap(s)" + (", with velocity" if g.v is not None else "")
                       + (", with biases" if g.b_g is not None else ""))
        if self.landmarks is not None:
            out.append(f"landmarks (truth): {len(self.landmarks.track_id)} tracks of "
                       f"{len(np.unique(self.landmarks.point_id))} points")
        if self.calibration is not None:
            out.append(self.calibration.summary())
        return "\n".join(out)
