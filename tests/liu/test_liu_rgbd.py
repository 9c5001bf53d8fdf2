"""Liu's RGB-D (u, v, d) setting (eqs. 3-6) in the three estimators: the depth row in the back-end's
landmark rows (previo._core Problem.add_rgbd_observations), the sequence's depths, noise-free recovery,
agreement with the naive MAP and the gain over monocular features, `liu-table1 --rgbd`, bad input."""

import argparse

import numpy as np
import pytest
from previo._core import KeyframeState, Problem, VisionModel, VisionOptions, solve
from previo.experiments import liu_table1
from previo.liu import METHODS, make_sequence, solve_one_off


def test_sequence_depths_are_the_true_camera_depths_with_the_stated_noise():
    clean = make_sequence(4, 10, seed=3, imu_noise=False, camera_noise=False, rgbd=True)
    noisy = make_sequence(4, 10, seed=3, rgbd=True, depth_sigma=0.02)
    T = clean.vision.camera
    for j, f in enumerate(clean.frames):
        ids, xn = clean.obs[j]
        # back-projecting (u, v, d) at the true pose lands every feature of a track on one world point
        P_W = (clean.R[f] @ (T.R_BC @ (clean.depth[j][:, None] * np.column_stack([xn, np.ones(len(ids))])).T
                             + T.t_BC[:, None])).T + clean.p[f]
        if j == 0:
            first = dict(zip(ids.tolist(), P_W, strict=False))
        common = [k for k, i in enumerate(ids.tolist()) if i in first]
        assert len(common) > 20
        assert max(np.linalg.norm(P_W[k] - first[ids[k]]) for k in common) < 1e-9
    err = np.concatenate([n - c for n, c in zip(noisy.depth, clean.depth, strict=False)])
    assert abs(np.std(err) / 0.02 - 1.0) < 0.1 and abs(np.mean(err)) < 0.005, (np.std(err), np.mean(err))
    assert np.array_equal(noisy.obs[1][1], make_sequence(4, 10, seed=3).obs[1][1])  # same (u, v) data
    assert noisy.vision.depth_sigma == 0.02 and make_sequence(4, 10, seed=3).depth is None


@pytest.fixture(scope="module")
def rgbd_noise_free():
    return make_sequence(6, 10, seed=3, imu_noise=False, camera_noise=False, rgbd=True)


# The same tolerances as the monocular noise-free test (test_liu_estimators.py): measured here naive 3e-14 m,
# preintegrated ~1e-8 m (the first-order bias update).
@pytest.mark.parametrize("method,tol_p,tol_v", [("naive", 1e-9, 1e-8), ("euler", 1e-6, 1e-5), ("manifold", 1e-6, 1e-5)])
def test_rgbd_noise_free_recovers_truth(rgbd_noise_free, method, tol_p, tol_v):
    e = solve_one_off(rgbd_noise_free, method)
    assert str(e.reports[0].status).endswith("CONVERGED"), e.reports[0]
    assert e.errors["position"] < tol_p and e.errors["velocity"] < tol_v, e.errors
    assert e.reports[0].final_cost < 1e-6 * e.reports[0].initial_cost


# With noise: preintegrated MAP errors within 10% of the naive MAP (the check), and the depths make
# the 10-frame velocity / scale observable: measured dX 0.0085 (RGB-D) vs 0.387 (monocular) at seed 0;
# asserted: RGB-D at least 5x smaller than monocular.
def test_rgbd_table_matches_naive_and_beats_monocular():
    quiet = {"log": lambda *a, **k: None}
    rows = liu_table1.run_table([10], 10, seed=0, repeats=1, init_biases="truth", naive_max=None, rgbd=True, **quiet)
    by = {r["method"]: r for r in rows}
    assert set(by) == set(METHODS)
    for r in rows:
        assert r["status"] == "CONVERGED", r
    for m in ("euler", "manifold"):
        assert abs(by[m]["dX"] / by["naive"]["dX"] - 1.0) < 0.10, (m, by[m]["dX"], by["naive"]["dX"])
    mono = liu_table1.run_table([10], 10, seed=0, repeats=1, init_biases="truth", naive_max=None, **quiet)
    mono_dx = {r["method"]: r["dX"] for r in mono}["manifold"]
    assert by["manifold"]["dX"] < mono_dx / 5.0, (by["manifold"]["dX"], mono_dx)
    assert "naive / manifold" in liu_table1.format_table(rows, 10)


def test_liu_table1_rgbd_command(tmp_path, capsys):
    p = argparse.ArgumentParser()
    liu_table1.add_arguments(p)
    args = p.parse_args(["--rgbd", "--frames", "4", "--samples-per-frame", "5", "--repeats", "1"])
    args.out, args.seed = str(tmp_path), 0
    assert liu_table1.run(args) == 0
    out = capsys.readouterr().out
    assert "RGB-D (u, v, d) features, depth sigma 0.01 m" in out
    assert (tmp_path / "liu_table1.txt").read_text().count("CONVERGED") == 3
    args.depth_sigma = 0.0
    with pytest.raises(SystemExit, match="depth-sigma"):
        liu_table1.run(args)


def test_bad_depth_input_is_rejected():
    with pytest.raises(ValueError, match="depth_sigma"):
        make_sequence(3, 5, rgbd=True, depth_sigma=0.0)
    vo = VisionOptions()
    vo.model = VisionModel.LANDMARK
    p = Problem(vo)
    p.add_keyframe(KeyframeState())
    ids, uv = np.array([1, 2]), np.array([[0.1, 0.2], [0.0, 0.1]])
    with pytest.raises(ValueError, match="depth must be finite and > 0"):
        p.add_rgbd_observations(0, ids, uv, np.array([2.0, np.nan]))
    with pytest.raises(ValueError, match="same length"):
        p.add_rgbd_observations(0, ids, uv, np.array([2.0]))
    vo.model = VisionModel.STRUCTURELESS
    q = Problem(vo)
    q.add_keyframe(KeyframeState())
    with pytest.raises(ValueError, match="kLandmark"):
        q.add_observation(0, 0, np.array([0.1, 0.2]), 2.0)
    vo.depth_sigma = -1.0
    with pytest.raises(ValueError, match="depth_sigma"):
        Problem(vo)


def test_one_rgbd_view_determines_a_landmark():
    vo = VisionOptions()
    vo.model = VisionModel.LANDMARK
    p = Problem(vo)
    p.add_keyframe(KeyframeState())
    p.add_observation(7, 0, np.array([0.1, -0.2]), 3.0)
    p.add_observation(8, 0, np.array([0.1, 0.2]))
    solve(p)
    status = p.landmark_status()
    assert status[7] == "active" and status[8] == "too few views"
    # identity pose and extrinsics: the point is d (u, v, 1)
    assert np.allclose(p.landmark_points()[7], [0.3, -0.6, 3.0], atol=1e-12)
