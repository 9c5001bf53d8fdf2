"""The incremental smoother over the whole run in the pipeline (`backend.smoother: full`,
docs/pipeline.md "Smoother", docs/incremental_smoothing.md): landmark ids seen again tie the run together,
so its final estimate beats the fixed-lag window's on a revisiting flight; a run longer than
`backend.full_max_keyframes` continues in a new smoother (the memory bound); the key is validated."""

from __future__ import annotations

import numpy as np
import pytest
from previo.backend import Vio
from previo.eval import ate
from previo.pipeline import Pipeline, PipelineConfig, smoothed_states, track_source
from previo.pipeline.output import _gt
from previo.sim import scenario, simulate
from previo.sim.reobserved import one_id_per_point


def _run(ds, backend):
    cfg = PipelineConfig.from_dict({"backend": backend})
    p = Pipeline(ds.imu, ds.calibration, ds.calibration.imu, cfg)
    r = p.run(track_source(ds.tracks, cfg.input.keyframe_every))
    t = [f.t_ns for f in r.frames]
    final = ate(_gt(t, smoothed_states(r, p.imu, ds.calibration.imu)), ds.ground_truth)
    online = ate(_gt(t, [f.causal for f in r.frames]), ds.ground_truth)
    return r, final, online


@pytest.fixture(scope="module")
def revisiting():
    """Still for 4 s, then a room flight that keeps seeing the same walls: one landmark id per simulated
    point (12 s, 1 px noise, seed 1)."""
    sc = scenario("standstill-start", 1, 12.0)
    ds = simulate(sc)
    ds.tracks = one_id_per_point(ds.tracks, ds.landmarks, sc.landmarks)
    return ds


def test_full_smoothing_ties_the_revisits_together(revisiting):
    """Measured: final rmse 0.13 cm (full) against 0.29 cm (fixed-lag), online 0.41 / 0.54 cm."""
    r_full, final_full, online_full = _run(revisiting, {"smoother": "full"})
    _, final_fl, online_fl = _run(revisiting, {"smoother": "fixed-lag"})
    print(f"final rmse: full {final_full.rmse * 100:.2f} cm, fixed-lag {final_fl.rmse * 100:.2f} cm; online "
          f"{online_full.rmse * 100:.2f} / {online_fl.rmse * 100:.2f} cm")
    assert len(r_full.frames) == len(revisiting.tracks.frame_t_ns)
    assert final_full.rmse < 0.7 * final_fl.rmse
    assert online_full.rmse < 1.5 * online_fl.rmse
    assert not [e for e in r_full.events if e["kind"] in ("inconsistent", "smoother_reset")], r_full.events


def test_a_run_beyond_the_keyframe_bound_continues_in_a_new_smoother(revisiting):
    """full_max_keyframes: 12 on a run of ~40 keyframes: three restarts, every frame posed, the estimate
    still within a few cm."""
    r, final, online = _run(revisiting, {"smoother": "full", "full_max_keyframes": 12})
    restarts = [e for e in r.events if e["kind"] == "smoother_restart"]
    assert len(restarts) >= 2, r.events
    assert len(r.frames) == len(revisiting.tracks.frame_t_ns)
    assert all(f.causal is not None for f in r.frames)
    print(f"{len(restarts)} restarts; final rmse {final.rmse * 100:.2f} cm, online {online.rmse * 100:.2f} cm")
    assert final.rmse < 0.03 and online.rmse < 0.03


@pytest.mark.parametrize("key,value", [("smoother", "isam"), ("full_max_keyframes", 0)])
def test_bad_smoother_settings_are_refused_naming_the_key(key, value):
    with pytest.raises(ValueError, match=f"backend.{key}"):
        PipelineConfig.from_dict({"backend": {key: value}})


def test_vio_runs_either_smoother_with_the_online_callback():
    ds = simulate(scenario("figure-eight", 0, 6.0))
    gt = ds.ground_truth
    from previo.backend import KeyframeState
    from previo.geometry.rotations import quat_to_rot

    x0 = KeyframeState(quat_to_rot(gt.q[0]), gt.p[0], gt.v[0], gt.b_a[0], gt.b_g[0])
    P0 = np.diag([1e-6] * 6 + [1e-4] * 3 + [1e-4] * 3 + [1e-6] * 3)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = ds.calibration.R_BC, ds.calibration.t_BC
    out = {}
    for kind in ("fixed-lag", "full"):
        seen = []
        res = Vio(ds.calibration.imu, T, keyframe_every=2, smoother=kind).run(
            ds.imu.t_ns, ds.imu.acc, ds.imu.gyro, ds.tracks, x0, P0, on_estimate=seen.append)
        assert len(seen) == len([t for t in ds.tracks.frame_t_ns if ds.imu.t_ns[0] <= t <= ds.imu.t_ns[-1]])
        out[kind] = ate(res.trajectory(), gt).rmse
    print(f"Vio final rmse: {out}")
    assert out["full"] < 0.05 and out["fixed-lag"] < 0.05
    with pytest.raises(ValueError, match="smoother"):
        Vio(ds.calibration.imu, T, smoother="isam2")
