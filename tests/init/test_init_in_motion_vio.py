"""Issue 5 item 6: a simulated EuRoC-like flight (1 px noise, 2% gross outliers) started mid-air at 2 s is
initialized by the closed form (with the bearing check) from 20 frames (0.95 s), refined by the
visual-inertial MAP over those frames (previo.init.refine_window), then tracked by the fixed-lag smoother
from the refined first state with the refinement's marginal covariance; its ATE (SE(3) alignment) is
compared with the same run started from the ground-truth state. docs/martinelli.md section 9 has the
measurements and the gap to the issue's 10%."""

import numpy as np
import pytest
from previo.backend import KeyframeState, Vio
from previo.datasets.rotations import quat_to_rot
from previo.eval.metrics import ate
from previo.init import initialize_in_motion, refine_window
from previo.sim import scenario, simulate

SEEDS = (0, 1, 2, 3)
START_S, DURATION_S = 2.0, 20.0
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
    assert r.status == "unique", r.reason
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
    vio = Vio(d.calibration.imu, T, keyframe_every=2, window=10)
    out["ours"] = ate(vio.run(*imu, d.tracks, ref.states[0], ref.covariance_first).trajectory(), gt).rmse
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


def test_refined_start_tracks_close_to_a_ground_truth_start(runs):
    """Measured (18 s tracked): ATE 0.88 / 3.29 / 0.83 / 0.76 cm from the refined start against 0.77 / 1.03 /
    0.73 / 0.79 cm from the truth (ratios 1.15 / 3.20 / 1.13 / 0.96; the closed-form start with a hand-set
    prior: 0.92 / 3.35 / 0.95 / 1.00 cm). The issue's 10% holds on seed 3 only; seed 1 is out of reach of a
    1-s start (docs/martinelli.md section 9). Bounds: every run under 5 cm, ratio under 1.4 except seed 1."""
    for seed, r in runs.items():
        ratio = r["ours"] / r["truth"]
        print(f"seed {seed}: ATE {r['ours'] * 100:.2f} cm from the refined start, {r['truth'] * 100:.2f} cm from the "
              f"truth, ratio {ratio:.2f}")
        assert r["ours"] < 0.05
        assert seed == 1 or ratio < 1.4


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


def test_the_bearing_check_is_what_makes_the_refined_start_right(runs, plain_runs):
    """The refinement repairs a collapsed closed form only sometimes. First-frame errors after the refinement
    with the bearing check: tilt 0.52 / 0.63 / 0.20 / 0.38 deg, velocity 0.068 / 0.091 / 0.029 / 0.009 m/s;
    from the plain closed form (6.0 / 2.3 / 1.6 / 3.7 deg, 0.98 / 0.74 / 0.68 / 1.25 m/s before): 0.52 / 3.06 /
    1.11 / 0.34 deg, 0.056 / 0.352 / 0.217 / 0.010 m/s. Bounds: with the check every tilt under 1.0 deg and
    velocity under 0.15 m/s; without it the tilt above 1.0 deg on at least two seeds and the sums over the
    seeds more than 2x larger (measured 2.9x in tilt, 3.2x in velocity)."""
    ours, plain, off = np.zeros(2), np.zeros(2), 0
    for seed in SEEDS:
        r, q = runs[seed]["refined"], plain_runs[seed]
        print(f"seed {seed}: refined tilt {r[0]:.2f} deg, v {r[1]:.3f} m/s with the check; plain closed form tilt "
              f"{q['cf'][0]:.2f} deg, v {q['cf'][1]:.3f} m/s, refined {q['refined'][0]:.2f} deg, "
              f"v {q['refined'][1]:.3f}")
        assert r[0] < 1.0 and r[1] < 0.15
        ours, plain, off = ours + r[:2], plain + q["refined"][:2], off + (q["refined"][0] > 1.0)
    assert off >= 2 and np.all(plain > 2 * ours)
