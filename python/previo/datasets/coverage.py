"""Whether a dataset's camera and IMU streams cover the same time: a camera folder holding 0.95 s of a
145 s IMU recording opens and runs, but only the overlap can be estimated, which is easy to miss.
`previo info` prints the warning and `previo run` logs it and records it as a `stream_spans` event
(docs/datasets.md)."""

from __future__ import annotations

# Warn when the streams' overlap is less than this fraction of the longer stream's span.
MIN_OVERLAP_FRACTION = 0.5


def camera_stamps(ds):
    """The camera stream's stamps [ns]: the image frames, else the feature-track frames, else None."""
    if ds.frames is not None and len(ds.frames):
        return ds.frames.t_ns
    if ds.tracks is not None and ds.tracks.num_frames:
        return ds.tracks.frame_t_ns
    return None


def span_mismatch(ds) -> str | None:
    """A one-line warning when the camera and IMU spans differ a lot (see MIN_OVERLAP_FRACTION), else None."""
    cam = camera_stamps(ds)
    if cam is None or len(ds.imu) < 2 or len(cam) < 2:
        return None
    c0, c1, i0, i1 = int(cam[0]), int(cam[-1]), int(ds.imu.t_ns[0]), int(ds.imu.t_ns[-1])
    longer = max(c1 - c0, i1 - i0)
    overlap = max(0, min(c1, i1) - max(c0, i0))
    if longer <= 0 or overlap >= MIN_OVERLAP_FRACTION * longer:
        return None
    return (f"camera and IMU spans differ: camera {(c1 - c0) * 1e-9:.3f} s ({len(cam)} frames), IMU "
            f"{(i1 - i0) * 1e-9:.3f} s, overlapping {overlap * 1e-9:.3f} s ({100 * overlap / longer:.1f}% of the "
            "longer); only the overlap can be estimated: check for a truncated cam0/data.csv or imu0/data.csv")
