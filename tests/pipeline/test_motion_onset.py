"""Standstill and motion onset (docs/backend.md, "Standstill and motion onset"): zero-velocity factors
while the data say the vehicle is at rest, released at a late-detected smooth start, so that the online
estimate does not run away when the motion begins; a constant velocity is not taken for rest; the online
estimate reaches a callback frame by frame."""

from __future__ import annotations

import numpy as np
import pytest
from previo.backend.standstill import interval_at_rest, median_disparity
from previo.eval import ate
from previo.pipeline import Pipeline, PipelineConfig, smoothed_states, track_source
from previo.pipeline.output import _gt
from previo.sim import scenario, simulate


def _run(name, seed, duration, config=None, on_estimate=None):
    ds = simulate(scenario(name, seed, duration))
    p = Pipeline(ds.imu, ds.calibration, ds.calibration.imu, config)
    r = p.run(track_source(ds.tracks, PipelineConfig().input.keyframe_every), on_estimate=on_estimate)
    t = [f.t_ns for f in r.frames]
    final = ate(_gt(t, smoothed_states(r, p.imu, ds.calibration.imu)), ds.ground_truth)
    online = ate(_gt(t, [f.causal for f in r.frames]), ds.ground_truth)
    return r, final, online


@pytest.mark.parametrize("seed", [0, 2])
def test_standstill_then_ramp_online_estimate_does_not_run_away(seed):
    """Still for 4 s, then a smooth 2 s ramp into a room flight (simulated tracks, 1 px noise). Without
    the zero-velocity factors the online estimate of seed 0 ran away by 33.7 cm after the start (12.1 cm
    rmse); measured now: max 2.7-3.0 / 1.9 cm after the start, rmse 1.1 / 0.8 cm (seeds 0 / 2, 20 s runs)."""
    r, final, online = _run("standstill-start", seed, 10.0)
    onsets = [e for e in r.events if e["kind"] == "motion_onset"]
    assert len(onsets) == 1, r.events
    t_onset = (onsets[0]["t_ns"] - r.frames[0].t_ns) * 1e-9
    assert 4.0 <= t_onset <= 4.7, t_onset  # the ramp starts at 4 s and builds up slowly
    late = online.errors[online.t_s >= 4.0]
    print(f"seed {seed}: onset detected at {t_onset:.2f} s; online rmse {online.rmse * 100:.2f} cm, max after the "
          f"start {late.max() * 100:.2f} cm; final {final.rmse * 100:.2f} cm")
    assert late.max() < 0.05
    assert online.rmse < 2.5 * final.rmse


@pytest.mark.slow
def test_without_zero_velocity_factors_the_start_is_worse():
    """The same flight with tracking.zero_velocity off: the mechanism is what holds the estimate."""
    off = PipelineConfig.from_dict({"tracking": {"zero_velocity": False}})
    r_off, _, online_off = _run("standstill-start", 0, 10.0, off)
    _, _, online_on = _run("standstill-start", 0, 10.0)
    assert not [e for e in r_off.events if e["kind"] in ("motion_onset", "standstill")]
    print(f"online rmse: zero-velocity factors {online_on.rmse * 100:.2f} cm, without {online_off.rmse * 100:.2f} cm")
    assert online_on.rmse < 0.5 * online_off.rmse


def test_rest_test_needs_both_the_imu_and_the_images():
    """At rest the IMU means match gravity and the biases and the tracks stay put. A constant velocity
    looks exactly like rest to the IMU; the tracks' motion tells it apart. A turn or an acceleration fails
    the IMU test."""
    rng = np.random.default_rng(0)
    R = np.eye(3)
    ba, bg = np.array([0.05, -0.02, 0.1]), np.array([0.01, 0.0, -0.02])
    acc = R.T @ np.array([0.0, 0.0, 9.81]) + ba + 0.3 * rng.standard_normal((60, 3))  # vibration
    gyro = bg + 0.01 * rng.standard_normal((60, 3))
    assert interval_at_rest(acc, gyro, R, ba, bg, 9.81)
    assert not interval_at_rest(acc + [0.3, 0.0, 0.0], gyro, R, ba, bg, 9.81)
    assert not interval_at_rest(acc, gyro + [0.0, 0.0, 0.05], R, ba, bg, 9.81)
    assert not interval_at_rest(acc[:0], gyro[:0], R, ba, bg, 9.81)
    ids = np.arange(30)
    xn = rng.uniform(-0.5, 0.5, (30, 2))
    still, n = median_disparity(ids, xn, ids[::-1], (xn + 1e-3 * rng.standard_normal((30, 2)))[::-1])
    moving, _ = median_disparity(ids, xn, ids, xn + [0.02, 0.0])
    assert n == 30 and still < 3.0 / 458 < moving
    assert median_disparity(ids[:5], xn[:5], ids[5:10], xn[5:10])[1] == 0


def test_a_start_in_motion_sees_no_rest_and_estimates_stream_to_the_callback():
    """A start in motion (closed form over the first frames) never stops: no zero-velocity factor. Every
    posed frame reaches on_estimate as it is made, in time order, as the run records it."""
    seen = []
    r, final, online = _run("euroc-like", 0, 8.0, on_estimate=seen.append)
    assert r.segments[0].method == "in-motion"
    assert not [e for e in r.events if e["kind"] in ("motion_onset", "standstill")], r.events
    assert [e.t_ns for e in seen] == [f.t_ns for f in r.frames]
    assert all(a is b for a, b in zip(seen, r.frames, strict=False))
    print(f"in motion: online rmse {online.rmse * 100:.2f} cm, final {final.rmse * 100:.2f} cm")
    # Measured 3.98 cm online (the closed form's first second), 0.21 cm final: the same as before the
    # zero-velocity factors and the refinement (docs/backend.md, "The online estimate").
    assert online.rmse < 0.06
