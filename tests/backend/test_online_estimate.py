"""The online estimate of every frame (docs/backend.md, "The online estimate"): frames between keyframes
refined against the window's points, with a covariance that a Monte Carlo NEES holds to its bounds, and
the callback that feeds a controller."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2
from simdata import P0, simulate, truth_at, truth_state

from previo.backend import Vio

RUNS = 20


def _online(seed: int, duration: float = 6.0):
    d, T = simulate(seed=200 + seed, duration=duration)
    rng = np.random.default_rng(seed)
    x0 = truth_state(d.ground_truth, 0).retract(np.linalg.cholesky(P0) @ rng.standard_normal(15))
    out = []
    vio = Vio(d.calibration.imu, T, loss="none", keyframe_every=3, window=10, camera=d.calibration.camera)
    res = vio.run(d.imu.t_ns, d.imu.acc, d.imu.gyro, d.tracks, x0, P0, on_estimate=out.append)
    return d, res, out


def test_every_frame_gets_an_online_estimate_in_time_order():
    d, res, out = _online(0, duration=3.0)
    t = np.array([e.t_ns for e in out])
    frames = np.array([f.t_ns for f in d.tracks])
    assert np.array_equal(t, frames[frames <= res.t_ns[-1]])
    assert np.array_equal(t[[e.keyframe for e in out]], res.t_ns)
    # Keyframes: the smoother's estimate right after their update; frames between: refined, with covariance.
    for e, x in zip([e for e in out if e.keyframe], res.causal_states, strict=False):
        assert np.allclose(e.x.p, x.p, atol=1e-12)
    assert all(e.covariance is not None and e.covariance.shape == (9, 9) for e in out)
    truth = truth_at(d.ground_truth, t)
    err = np.array([np.linalg.norm(e.x.p - x.p) for e, x in zip(out, truth, strict=False)])
    print(f"online position error: median {np.median(err) * 100:.2f} cm, max {err.max() * 100:.2f} cm")
    # Measured: median 1.5 cm, max 3.9 cm (in the first second, from a prior drawn around the truth).
    assert np.median(err) < 0.025 and err.max() < 0.06, (np.median(err), err.max())


@pytest.mark.slow
def test_monte_carlo_nees_of_the_online_pose():
    """20 runs, 6 s each (euroc-like, 1 px noise whitened through the distortion), keyframes every 3rd
    frame; NEES of the online [dphi, dp, dv] at the last refined frame (between keyframes) and at the last
    keyframe, each the mean over 20 runs inside the two-sided 95% bounds of chi^2(9 * 20) / 20."""
    frame, key = [], []
    for seed in range(RUNS):
        d, _, out = _online(seed)
        last_frame = [e for e in out if not e.keyframe][-1]
        last_key = [e for e in out if e.keyframe][-1]
        for e, acc in ((last_frame, frame), (last_key, key)):
            x = truth_at(d.ground_truth, np.array([e.t_ns]))[0]
            err = e.x.local(x)[:9]
            acc.append(float(err @ np.linalg.solve(e.covariance, err)))
    lo, hi = chi2.ppf([0.025, 0.975], 9 * RUNS) / RUNS
    print(f"online NEES (9 dof) over {RUNS} runs: refined frames {np.mean(frame):.2f}, keyframes {np.mean(key):.2f}, "
          f"bounds [{lo:.2f}, {hi:.2f}]")
    assert lo <= np.mean(key) <= hi
    assert lo <= np.mean(frame) <= hi
