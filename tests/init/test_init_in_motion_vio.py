"""Initialization in motion: a simulated EuRoC-like flight (1 px noise, 2% gross outliers) started mid-air at 2 s is
initialized by the closed form (with the bearing check) from 20 frames (0.95 s), refined by the
visual-inertial MAP over those frames (previo.init.refine_window), then tracked by the fixed-lag smoother
from the refined first state with the refinement's prior, the window's frames replayed, and no
marginalization over the first 7 s (initial_span_s); its ATE (SE(3) alignment) is compared with the same
smoother started from the ground-truth state. docs/martinelli.md section 9 has the measurements."""

import numpy as np
import pytest
from previo.backend import KeyframeState, Vio
from previo.geometry.rotations import quat_to_rot
from previo.eval.metrics import ate
from previo.init import InitStatus, initialize_in_motion, refine_window
from previo.sim import scenario, simulate

SEEDS = (0, 1, 2, 3)
START_S, DURATION_S = 2.0, 20.0
SPAN_S = 7.0  # no marginalization before the window spans this long (as the pipeline's init.in_motion_span_s)
P_TRUTH = np.diag([1e-6] * 3 + [1e-6] * 3 + [1e-4] * 3 + [1e-4] * 3 + [1e-6] * 3)


def _errors(gt, t_ns, x):
    """(tilt error [deg], |v| error in the body frame [m/s], |b_a| error, |b_g| error) at stamp t_ns."""
    k = int(np.searchsorted(gt.t_ns, t_ns))
    R = quat_to_rot(gt.q[k])
    up, up_true = x.R.T @ [0.0, 0.0, 1.0], R.T @ [0.0, 0.0, 1.0]
    return (float(np.degrees(np.arccos(np.clip(up @ up_true, -1.0, 1.0)))),
            float(np.linalg.norm(x.R.T @ x.v - R.T @ gt.v[k])), float(np.linalg.norm(x.bias_acc - gt.b_a[k])),
            float(np.linalg.norm(x.bias_gyro - gt.b_g[k])))


def _run(seed, bearing_check=True, track=True):
    """{'cf', 'refined': _errors of the closed-form and the refined state at the first frame, 'ref': the
    WindowRefinement, and when tracked 'ours', 'truth': ATE [m] from the refined and the true start}."""
    d = simulate(scenario("euroc-like", seed, DURATION_S))
    t_start = int(d.imu.t_ns[0] + START_S * 1e9)
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, t_start_ns=t_start, min_frames=20, max_frames=20,
                             imu_params=d.calibration.imu, bearing_check=bearing_check)
    assert r.status is InitStatus.UNIQUE, r.reason
    assert r.t_ns - t_start < 1e8 and r.frames_used == 20  # the 20 frames span 0.95 s
    ref = refine_window(d.imu, d.tracks, d.calibration, r, d.calibration.imu)
    gt = d.ground_truth
    out = {"cf": _errors(gt, r.t_ns, ref.initial[0]), "refined": _errors(gt, r.t_ns, ref.states[0]), "ref": ref}
    if not track:
        return out
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = d.calibration.R_BC, d.calibration.t_BC
    i0 = int(np.searchsorted(d.imu.t_ns, r.t_ns))
    imu = (d.imu.t_ns[i0:], d.imu.acc[i0:], d.imu.gyro[i0:])
    vio = Vio(d.calibration.imu, T, keyframe_every=2, window=10, camera=d.calibration.camera, initial_span_s=SPAN_S)
    out["ours"] = ate(vio.run(*imu, d.tracks, ref.states[0], ref.prior_covariance).trajectory(), gt).rmse
    k = int(np.searchsorted(gt.t_ns, r.t_ns))
    xt = KeyframeState(quat_to_rot(gt.q[k]), gt.p[k], gt.v[k], gt.b_a[k], gt.b_g[k])
    out["truth"] = ate(vio.run(*imu, d.tracks, xt, P_TRUTH).trajectory(), gt).rmse
    return out


@pytest.fixture(scope="module")
def runs():
    return {seed: _run(seed) for seed in SEEDS}


@pytest.fixture(scope="module")
def plain_runs():
    return {seed: _run(seed, bearing_check=False, track=False) for seed in SEEDS}


@pytest.mark.slow
def test_refined_start_tracks_close_to_a_ground_truth_start(runs):
    """Measured (18 s tracked, pixel noise whitened through the distortion in both runs): ATE 0.41 / 0.54 /
    0.34 / 0.73 cm from the refined start against 0.40 / 0.52 / 0.36 / 0.68 cm from the truth (ratios 1.02 /
    1.05 / 0.96 / 1.06). Without the 7 s initial span the same starts give 1.18 / 2.39 / 1.15 / 0.99: over the
    first second b_a and tilt are not separable (0.2-0.6 deg off), and a window of 1 s marginalizes the
    first keyframes before the turns separate them. Bounds: the issue's, every ratio under 1.10, and every
    run under 1 cm."""
    for seed, r in runs.items():
        ratio = r["ours"] / r["truth"]
        print(f"seed {seed}: ATE {r['ours'] * 100:.2f} cm from the refined start, {r['truth'] * 100:.2f} cm from the "
              f"truth, ratio {ratio:.2f}")
        assert r["ours"] < 0.01
        assert ratio < 1.10


def test_refinement_estimates_the_gyro_bias(runs):
    """Gyro-bias error at the first frame: closed form (its bias refinement on the bearing angles) 0.0014 /
    0.0221 / 0.0124 / 0.0097 rad/s, refined 0.0015 / 0.0008 / 0.0002 / 0.0026 rad/s, each within 3 of its
    marginal sigmas (norms 1.1 / 1.5 / 1.7 / 2.6e-3). The accelerometer bias is not resolved over 1 s
    (marginal sigma 0.05 = its prior on at least one axis) and the tilt stays 0.2-0.6 deg off
    (sigma_acc_bias / g = 0.3 deg). Bounds: every refined b_g error under 0.004 rad/s and within 3 sigma,
    their sum under a fifth of the closed form's (measured a ninth)."""
    cf = ref = 0.0
    for seed, r in runs.items():
        sig = np.sqrt(np.diag(r["ref"].covariance_first))
        print(f"seed {seed}: closed form tilt {r['cf'][0]:.2f} deg, v {r['cf'][1]:.3f} m/s, b_a {r['cf'][2]:.3f}, "
              f"b_g {r['cf'][3]:.4f}; refined {r['refined'][0]:.2f} deg, v {r['refined'][1]:.3f}, b_a "
              f"{r['refined'][2]:.3f}, b_g {r['refined'][3]:.4f}; sigma v {sig[6:9].round(3)}, "
              f"b_a {sig[9:12].round(3)}, b_g {sig[12:15].round(4)}; {r['ref'].report.status} in "
              f"{r['ref'].report.iterations} iterations")
        assert r["refined"][3] < 0.004 and r["refined"][3] < 3 * np.linalg.norm(sig[12:15])
        cf, ref = cf + r["cf"][3], ref + r["refined"][3]
    assert ref < cf / 5


def test_the_bearing_check_is_what_makes_the_closed_form_right(runs, plain_runs):
    """The bearing check gives a closed form close to the truth: first-frame tilt 0.68 / 0.61 / 0.11 / 0.22 deg
    and velocity 0.147 / 0.138 / 0.050 / 0.046 m/s with it, 6.0 / 2.3 / 1.6 / 3.7 deg and 0.98 / 0.74 / 0.68 /
    1.25 m/s from the plain (collapsed) closed form. The refinement over the window reaches the same minimum
    from either: 0.60 / 0.61 / 0.15 / 0.34 deg with the check, 0.56 / 0.63 / 0.14 / 0.31 deg without.
    Bounds: with the check every closed-form tilt under 1.0 deg and velocity under 0.2 m/s; without it the
    closed-form sums over the seeds more than 3x larger; both refined tilts under 1.0 deg, within 0.1 deg
    and 0.03 m/s of each other."""
    cf, cf_plain = np.zeros(2), np.zeros(2)
    for seed in SEEDS:
        c, r, q = runs[seed]["cf"], runs[seed]["refined"], plain_runs[seed]
        print(f"seed {seed}: closed form tilt {c[0]:.2f} deg, v {c[1]:.3f} m/s with the check, {q['cf'][0]:.2f} deg, "
              f"{q['cf'][1]:.3f} m/s without; refined {r[0]:.2f} / {q['refined'][0]:.2f} deg, "
              f"{r[1]:.3f} / {q['refined'][1]:.3f} m/s")
        assert c[0] < 1.0 and c[1] < 0.2
        assert r[0] < 1.0 and r[1] < 0.2
        assert abs(r[0] - q["refined"][0]) < 0.1 and abs(r[1] - q["refined"][1]) < 0.03
        cf, cf_plain = cf + c[:2], cf_plain + q["cf"][:2]
    assert np.all(cf_plain > 3 * cf)
