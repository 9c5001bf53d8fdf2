"""The run.json summary (docs/pipeline.md, "Run directory") as rows a person reads: named fields, counts in
words, durations in seconds after the first frame, rounded numbers; unknown keys are kept, formatted."""

from __future__ import annotations

import numbers


def _num(v) -> str:
    if isinstance(v, bool) or not isinstance(v, numbers.Number):
        return str(v)
    if isinstance(v, numbers.Integral):
        return f"{v:,}".replace(",", " ") if abs(int(v)) >= 10_000 else str(v)
    return f"{v:.4g}"


def _value(v) -> str:
    if isinstance(v, dict):
        return ", ".join(f"{k.replace('_', ' ')} {_value(x)}" for k, x in v.items())
    if isinstance(v, (list, tuple)):
        return "; ".join(_value(x) for x in v) if v else "none"
    return "-" if v is None else _num(v)


def _seconds(t_ns, t0_ns) -> str:
    return f"t = {(int(t_ns) - t0_ns) * 1e-9:.2f} s"


def _ms(v) -> str:
    return "-" if v is None else f"{v:.3g} ms"


def run_table_rows(info: dict, t0_ns: int | None) -> list[tuple[str, str]]:
    """(field, text) rows; t0_ns: the stamp times are given after (the first frame), or None for raw ns."""
    info = dict(info)
    t0 = t0_ns if t0_ns is not None else 0
    rows = []

    def take(key, label, fmt=_value):
        if key in info:
            rows.append((label, fmt(info.pop(key))))

    take("dataset", "dataset")
    take("kind", "kind")
    take("input", "input")
    take("imu_noise", "IMU noise")
    take("groundtruth", "ground truth")
    status = info.pop("status", None)
    stopped = info.pop("stopped", None)
    if status is not None:
        rows.append(("status", status + (f": {stopped}" if stopped else "")))
    frames = info.pop("frames", None)
    if isinstance(frames, dict):
        main = f"{frames.get('posed', '?')} posed of {frames.get('processed', '?')} processed"
        rest = [f"{v} {k.replace('_', ' ')}" for k, v in frames.items() if k not in ("posed", "processed") and v]
        rows.append(("frames", main + (f" ({', '.join(rest)})" if rest else "")))
    take("keyframes", "keyframes")
    segments = info.pop("segments", None)
    if isinstance(segments, list):
        rows.append(("segments", "; ".join(
            f"{k + 1}: {s.get('method', '?')} at {_seconds(s.get('t0_ns', t0), t0)}, {s.get('keyframes', '?')} keyframes"
            + (f", {s['resets']} reset(s)" if s.get("resets") else "") for k, s in enumerate(segments)) or "none"))
    take("reinitializations", "re-initializations")
    take("imu_only_frames", "IMU-only frames")
    events = info.pop("events", None)
    if isinstance(events, list):
        rows.append(("events", "\n".join(f"{_seconds(e.get('t_ns', t0), t0)}: {e.get('kind', '?')}: "
                                         f"{e.get('message', '')}" for e in events) or "none"))
    timing = info.pop("timing", None)
    if isinstance(timing, dict):
        t = dict(timing)
        parts = [f"{name} {_ms(t.pop(key, None))}" for name, key in (
            ("image load / frame", "load_ms_per_frame"), ("front-end / frame", "frontend_ms_per_frame"),
            ("back-end / keyframe", "backend_ms_per_keyframe"), ("back-end / frame", "backend_ms_per_frame"),
            ("whole / frame", "total_ms_per_frame"))]
        rtf, rtf_cpu = t.pop("realtime_factor", None), t.pop("realtime_factor_cpu", None)
        rows.append(("timing (medians)", ", ".join(parts) + (f", {_value(t)}" if t else "")))
        if rtf is not None:
            rows.append(("speed", f"{rtf:.1f}x real time (wall)" + (f", {rtf_cpu:.1f}x per CPU second" if rtf_cpu else "")))
    wall, cpu, data = info.pop("wall_s", None), info.pop("cpu_s", None), info.pop("data_s", None)
    if wall is not None or data is not None:
        rows.append(("duration", f"{_value(data)} s of data in {_value(wall)} s wall, {_value(cpu)} s CPU"))
    rows += [(k.replace("_", " "), _value(v)) for k, v in info.items()]
    return rows
