"""Fixed-lag smoother: Monte Carlo NEES over 20 simulated runs inside the chi-square bounds, bounded
cost per keyframe, and the failure modes of the issue (keyframes without features, outlier tracks,
divergence -> reset) through the Python API."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from previo import PreintegratedImu
from previo.backend import FixedLagSmoother, Vio, vision_options
from previo.eval.metrics import ate

from simdata import P0, simulate, truth_at, truth_state

RUNS = 20


@pytest.mark.slow
@pytest.mark.parametrize("marginalize_landmarks", [False, True])
def test_monte_carlo_nees_of_the_latest_keyframe(marginalize_landmarks):
    """Per run: initial state drawn from the prior around the truth, 6 s of flight, window 10; NEES of
    the full 15-dof state of the last keyframe with its marginal covariance, mean over 20 runs, inside the
    two-sided 95% bounds of chi^2(15 * 20) / 20 = [12.70, 17.49].

    The simulator adds 1 px noise in the distorted image, so the observations are whitened through the
    camera's distortion (Vio camera=, backend.pixel_whitening). Measured: 15.3 when the oldest keyframe's
    landmarks are marginalized into the prior (the default), 14.2 when its observations are dropped
    instead; without the whitening (isotropic noise in normalized coordinates assumed) 18.9 and 14.5, and
    the whole-sequence batch 19.7, i.e. the overconfidence was the noise model, not the marginalization."""
    nees = []
    L = np.linalg.cholesky(P0)
    for seed in range(RUNS):
        d, T = simulate(seed=100 + seed, duration=6.0)
        rng = np.random.default_rng(seed)
        x0 = truth_state(d.ground_truth, 0).retract(L @ rng.standard_normal(15))
        vio = Vio(d.calibration.imu, T, loss="none", keyframe_every=2, window=10,
                  marginalize_landmarks=marginalize_landmarks, camera=d.calibration.camera)
        res = vio.run(d.imu.t_ns, d.imu.acc, d.imu.gyro, d.tracks, x0, P0)
        truth = truth_at(d.ground_truth, res.t_ns[-1:])[0]
        e = res.states[-1].local(truth)
        nees.append(float(e @ np.linalg.solve(res.latest_covariance, e)))
    lo, hi = chi2.ppf([0.025, 0.975], 15 * RUNS) / RUNS
    mean = float(np.mean(nees))
    print(f"NEES mean {mean:.2f} over {RUNS} runs (15 dof, marginalize_landmarks={marginalize_landmarks}), "
          f"bounds [{lo:.2f}, {hi:.2f}]")
    assert lo <= mean <= hi


def test_keyframes_without_features_outliers_and_bounded_window():
    d, T = simulate(seed=3, duration=12.0, outliers=True)
    frames = [(f.t_ns, f.ids, f.xn) for f in d.tracks]
    empty = set(range(40, 60))  # 1 s with no features at all: the IMU chain carries the window
    frames = [(t, i[:0], uv[:0]) if k in empty else (t, i, uv) for k, (t, i, uv) in enumerate(frames)]
    x0 = truth_state(d.ground_truth, 0)
    res = Vio(d.calibration.imu, T, keyframe_every=2, window=10).run(d.imu.t_ns, d.imu.acc, d.imu.gyro, frames, x0, P0)
    assert res.resets == 0
    assert all(r.status.name != "FAILED" for r in res.reports)
    err = ate(res.trajectory(), d.ground_truth).rmse
    print(f"ATE with 2% outliers (Cauchy) and a 1 s feature gap: {err * 100:.2f} cm")
    assert err < 0.03


def test_diverging_update_resets_the_window():
    d, T = simulate(seed=4, duration=3.0)
    s = FixedLagSmoother(vision_options(T, 1 / 458))
    s.initialize(0.0, truth_state(d.ground_truth, 0), P0)
    bad = PreintegratedImu(d.calibration.imu)
    bad.integrate_batch(np.tile([1000.0, 0.0, 9.81], (20, 1)), np.zeros((20, 3)), 0.005)
    up = s.add_keyframe(0.1, bad, np.zeros(0, np.int64), np.zeros((0, 2)))
    assert up.reset and s.num_resets == 1 and len(s.window()) == 1
    with pytest.raises(ValueError, match="is not after the previous keyframe"):
        s.add_keyframe(0.1, bad, np.zeros(0, np.int64), np.zeros((0, 2)))
    with pytest.raises(ValueError, match="landmark 3 observed twice"):
        s.add_keyframe(0.2, bad, np.array([3, 3]), np.zeros((2, 2)))


def test_first_keyframe_observations_are_used_and_checked():
    """The first keyframe's observations join the window: with them, the landmarks seen by keyframes 0 and 1
    are triangulated (two views) in the first update; bad observations are rejected at initialize."""
    d, T = simulate(seed=5, duration=1.0)
    f0, f1 = d.tracks[0], d.tracks[2]
    x0 = truth_state(d.ground_truth, 0)
    pim = PreintegratedImu(d.calibration.imu)
    i0, i1 = np.searchsorted(d.imu.t_ns, [f0.t_ns, f1.t_ns])
    pim.integrate_batch(d.imu.acc[i0:i1], d.imu.gyro[i0:i1], np.diff(d.imu.t_ns[i0:i1 + 1]) * 1e-9)
    active = []
    for with_obs in (False, True):
        s = FixedLagSmoother(vision_options(T, 1 / 458))
        s.initialize(f0.t_ns * 1e-9, x0, P0, *((f0.ids, f0.xn) if with_obs else ()))
        active.append(s.add_keyframe(f1.t_ns * 1e-9, pim, f1.ids, f1.xn).report.active_landmarks)
    # Without them no landmark has two views after the first update; with them, the shared ones do.
    shared = len(np.intersect1d(f0.ids, f1.ids))
    print(f"active landmarks after the first update: {active}, shared: {shared}")
    assert active[0] == 0 and 0.8 * shared <= active[1] <= shared, (active, shared)
    s = FixedLagSmoother(vision_options(T, 1 / 458))
    with pytest.raises(ValueError, match="landmark 7 observed twice"):
        s.initialize(0.0, x0, P0, np.array([7, 7]), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="non-finite uv"):
        s.initialize(0.0, x0, P0, np.array([1]), np.full((1, 2), np.nan))
    with pytest.raises(ValueError, match="both landmark_ids and uv"):
        s.initialize(0.0, x0, P0, np.array([1]))


def test_initial_span_delays_marginalization():
    """FixedLagOptions.initial_span_s: the window keeps every keyframe until it spans the given time, then
    marginalizes down to `window` keyframes in one update and stays there; the first keyframe is re-estimated
    until it leaves. Keyframes every 0.1 s, window 5, span 0.95 s: up to 10 keyframes (0.9 s), then 5."""
    from previo.backend import FixedLagOptions, ImuStream

    d, T = simulate(seed=6, duration=3.0)
    frames = [(f.t_ns, f.ids, f.xn) for f in d.tracks][::2]
    st = ImuStream(d.imu.t_ns, d.imu.acc, d.imu.gyro)
    o = FixedLagOptions()
    o.window, o.initial_span_s = 5, 0.95
    s = FixedLagSmoother(vision_options(T, 1 / 458), o)
    s.initialize(frames[0][0] * 1e-9, truth_state(d.ground_truth, 0), P0, frames[0][1], frames[0][2])
    sizes, first = [], []
    for (ta, _, _), (tb, ids, uv) in zip(frames[:-1], frames[1:], strict=False):
        x = s.latest.x
        s.add_keyframe(tb * 1e-9, st.preintegrate(d.calibration.imu, ta, tb, x.bias_acc, x.bias_gyro), ids, uv)
        sizes.append(len(s.window()))
        first.append(s.history()[0].x.p.copy())
    assert sizes[:9] == list(range(2, 11)) and sizes[9:] == [5] * (len(sizes) - 9), sizes
    moved = [np.linalg.norm(b - a) for a, b in zip(first[:-1], first[1:], strict=False)]
    assert min(moved[:8]) > 0.0 and max(moved[9:]) == 0.0
    o.initial_span_s = -1.0
    with pytest.raises(ValueError, match="initial_span_s must be >= 0"):
        FixedLagSmoother(vision_options(T, 1 / 458), o)
