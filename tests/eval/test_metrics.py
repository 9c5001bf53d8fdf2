import numpy as np
import pytest

from previo.cli import main
from previo.datasets import Trajectory, write_tum
from previo.geometry.rotations import quat_to_rot, rot_to_quat
from previo.eval import ate, fig7_segment_lengths, load_trajectory, rpe
from previo.eval.metrics import align_trajectory


def circle(n=400, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 50_000_000
    a = np.linspace(0, 4 * np.pi, n)
    p = np.c_[3 * np.cos(a), 3 * np.sin(a), 1 + 0.3 * np.sin(3 * a)] + rng.normal(scale=noise, size=(n, 3))
    yaw = a + np.pi / 2
    q = np.c_[np.cos(yaw / 2), np.zeros(n), np.zeros(n), np.sin(yaw / 2)]
    return Trajectory(t, p, q)


def transformed(gt, yaw, t, s=1.0, tilt=0.0):
    c, sn = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]]) @ np.array(
        [[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    return Trajectory(gt.t_ns, s * gt.p @ R.T + t, rot_to_quat(R[None] @ quat_to_rot(gt.q)))


def test_alignments_remove_exactly_their_gauge():
    ref = circle()
    est = transformed(ref, 0.7, [1.0, -2.0, 0.5])
    assert ate(est, ref, "se3").rmse < 1e-9
    assert ate(est, ref, "posyaw").rmse < 1e-9  # yaw + translation only: exactly VIO's gauge
    assert ate(est, ref, "none").rmse > 1.0
    scaled = transformed(ref, 0.7, [1.0, -2.0, 0.5], s=1.1)
    r = ate(scaled, ref, "sim3")
    assert r.rmse < 1e-9 and r.scale == pytest.approx(1 / 1.1, rel=1e-9)
    assert ate(scaled, ref, "se3").rmse > 0.05
    tilted = transformed(ref, 0.7, [1.0, -2.0, 0.5], tilt=0.05)
    assert ate(tilted, ref, "se3").rmse < 1e-9 and ate(tilted, ref, "posyaw").rmse > 0.01
    back = align_trajectory(est, ref, "se3")
    np.testing.assert_allclose(back.p, ref.p, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(back.q * ref.q, axis=1)), 1.0, atol=1e-9)


def test_ate_of_noise_is_its_rms_and_window_crops():
    ref = circle()
    est = circle(noise=0.01, seed=3)
    r = ate(est, ref, "none")
    assert r.rmse == pytest.approx(0.01 * np.sqrt(3), rel=0.1)
    w = ate(est, ref, "none", window=(5.0, 10.0))
    assert w.n == 101 and w.t_s.min() >= 5.0 and w.t_s.max() <= 10.0


def test_rpe_of_a_scaled_trajectory_is_proportional_to_length():
    n = 400  # a straight flight: chord = path length, so a 2% scale error is 2% at every length
    ref = Trajectory(np.arange(n) * 50_000_000, np.c_[np.linspace(0, 20, n), np.zeros(n), np.ones(n)],
                      np.tile([1.0, 0, 0, 0], (n, 1)))
    est = Trajectory(ref.t_ns, 1.02 * ref.p, ref.q)
    res = rpe(est, ref, lengths=[2.0, 8.0])
    assert [s.length for s in res] == [2.0, 8.0]
    for s in res:
        assert s.percent == pytest.approx(2.0, rel=0.15)
    assert fig7_segment_lengths(720.0) == pytest.approx([10, 40, 90, 160, 250, 360])


def test_association_errors_are_clear():
    ref = circle()
    shifted = Trajectory(ref.t_ns + 10**12, ref.p, ref.q)
    with pytest.raises(ValueError, match="same clock"):
        ate(shifted, ref)
    with pytest.raises(ValueError, match="alignment"):
        ate(ref, ref, "bogus")
    with pytest.raises(FileNotFoundError):
        load_trajectory("/nonexistent/traj.txt")


@pytest.mark.slow
def test_openvins_v1_01_published_trajectory(shared_data, tmp_path, capsys):
    # The reference number: OpenVINS on V1_01, SE(3) alignment over 5.6-30 s: 1.27 cm.
    est = load_trajectory(shared_data / "peers/openvins_V1_01_easy.txt")
    ref = load_trajectory(shared_data / "groundtruth/V1_01_easy.csv")
    assert ate(est, ref, "se3", window=(5.6, 30.0)).rmse == pytest.approx(0.0127, abs=0.0002)
    assert ate(est, ref, "se3").rmse == pytest.approx(0.052, abs=0.001)
    assert main(["eval", str(shared_data / "peers/openvins_V1_01_easy.txt"),
                 str(shared_data / "groundtruth/V1_01_easy.csv"), "--window", "5.6", "30",
                 "--json", str(tmp_path / "m.json")]) == 0
    out = capsys.readouterr().out
    assert "rmse 1.27 cm" in out and "RPE" in out and (tmp_path / "m.json").exists()


def test_tum_round_trip_through_eval(tmp_path):
    ref = circle()
    write_tum(tmp_path / "ref.txt", ref)
    back = load_trajectory(tmp_path / "ref.txt")
    assert ate(back, ref, "none").rmse < 1e-12


def test_a_trajectory_that_never_moves_gives_a_clear_error():
    n = 50
    still = Trajectory(np.arange(n) * 50_000_000, np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)))
    with pytest.raises(ValueError, match="cannot se3-align"):
        ate(still, still, "se3")
    assert ate(still, still, "none").rmse == 0.0
