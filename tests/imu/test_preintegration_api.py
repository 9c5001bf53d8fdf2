"""The Python preintegration API: names, shapes, errors, and the batch path equal to the sample path."""

import pathlib
import subprocess
import sys

import numpy as np
import pytest

import previo

PARAMS = previo.ImuParams(1.6968e-4, 2.0e-3, 1.9393e-5, 3.0e-3)


def sequence(n=50, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)) + [0, 0, 9.81], rng.normal(size=(n, 3)), rng.uniform(0.004, 0.006, n)


def test_params_fields_and_validation():
    p = previo.ImuParams(1.0, 2.0, 3.0, 4.0, gravity=9.8)
    assert (p.gyro_noise_density, p.accel_noise_density, p.gyro_random_walk, p.accel_random_walk) == (1, 2, 3, 4)
    np.testing.assert_array_equal(p.gravity_vector, [0, 0, -9.8])
    with pytest.raises(ValueError, match="accel_noise_density"):
        previo.ImuParams(1.0, float("nan"), 3.0, 4.0)
    with pytest.raises(ValueError, match="gravity"):
        previo.ImuParams(1.0, 1.0, 1.0, 1.0, gravity=-9.81)


def test_params_from_euroc_yaml(shared_data):
    p = previo.ImuParams.from_yaml(str(shared_data / "euroc/V1_01_easy/mav0/imu0/sensor.yaml"))
    assert p.gyro_noise_density == 1.6968e-04 and p.gyro_random_walk == 1.9393e-05
    assert p.accel_noise_density == 2.0e-3 and p.accel_random_walk == 3.0e-3 and p.gravity == 9.81


def test_params_from_yaml_errors(tmp_path):
    with pytest.raises(ValueError, match="missing.yaml.*file not found"):
        previo.ImuParams.from_yaml(str(tmp_path / "missing.yaml"))
    f = tmp_path / "imu.yaml"
    f.write_text("%YAML:1.0\ngyroscope_noise_density: 1e-4\naccelerometer_noise_density: 1e-3\n"
                 "gyroscope_random_walk: 1e-5\n")
    with pytest.raises(ValueError, match="accelerometer_random_walk"):
        previo.ImuParams.from_yaml(str(f))
    f.write_text(f.read_text() + "accelerometer_random_walk: -3\n")
    with pytest.raises(ValueError, match="imu.yaml.*accelerometer_random_walk"):
        previo.ImuParams.from_yaml(str(f))


KALIBR_NESTED = """imu0:
  T_i_b: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
  accelerometer_noise_density: '2.0e-3'
  accelerometer_random_walk: 3.0e-3
  gyroscope_noise_density: "1.6968e-04"
  gyroscope_random_walk: 1.9393e-05
  rostopic: /imu0
  update_rate: 200.0
gravity: 9.79
"""


def test_one_imu_yaml_reader(tmp_path):
    """ImuParams.from_yaml and previo.datasets.read_imu_yaml are one reader: Kalibr's nested imu0:, quoted
    numbers and gravity are read the same by both."""
    from previo.datasets import read_imu_yaml

    f = tmp_path / "imu.yaml"
    f.write_text(KALIBR_NESTED)
    a, b = previo.ImuParams.from_yaml(f), read_imu_yaml(f)[0]
    for p in (a, b):
        assert (p.gyro_noise_density, p.accel_noise_density, p.gyro_random_walk, p.accel_random_walk,
                p.gravity) == (1.6968e-04, 2.0e-3, 1.9393e-05, 3.0e-3, 9.79)
    f.write_text(KALIBR_NESTED.replace("gravity: 9.79", "gravity: fast"))
    with pytest.raises(ValueError, match="field 'gravity'"):
        previo.ImuParams.from_yaml(f)


def test_extreme_finite_input_is_rejected_not_integrated():
    """Finite but absurd input (dt = 1e200, acc = 1e300) left inf/NaN deltas; now it is an error and the
    object is unchanged (ranges in cpp/include/previo/imu/preintegrated_imu.h)."""
    pim = previo.PreintegratedImu(PARAMS)
    pim.integrate([0, 0, 9.81], [0, 0, 0], 0.005)
    before = (pim.delta_t, pim.delta_p.copy(), pim.covariance.copy())
    for acc, gyro, dt, what in [([0, 0, 9.81], [0, 0, 0], 1e200, "dt must be in"),
                                ([0, 0, 9.81], [0, 0, 0], 1e-300, "dt must be in"),
                                ([1e300, 0, 0], [0, 0, 0], 0.005, "accelerometer"),
                                ([0, 0, 9.81], [0, 30000.0, 0], 0.005, "gyroscope")]:
        with pytest.raises(ValueError, match=what):
            pim.integrate(acc, gyro, dt)
        with pytest.raises(ValueError, match=what):
            pim.integrate_batch([acc], [gyro], [dt])
    assert pim.delta_t == before[0] and np.isfinite(pim.covariance).all()
    np.testing.assert_array_equal(pim.delta_p, before[1])
    with pytest.raises(ValueError, match="in \\[0, 100\\]"):
        previo.ImuParams(1e200, 1e-3, 1e-5, 1e-4)
    with pytest.raises(ValueError, match="gravity"):
        previo.ImuParams(1e-4, 1e-3, 1e-5, 1e-4, gravity=1e300)


def test_predict_and_corrected_check_their_arguments():
    pim = previo.PreintegratedImu(PARAMS)
    pim.integrate([0, 0, 9.81], [0, 0, 0.1], 0.005)
    z = np.zeros(3)
    nan = np.full(3, np.nan)
    with pytest.raises(ValueError, match="bias"):
        pim.corrected(nan, z)
    with pytest.raises(ValueError, match="bias"):
        pim.predict(np.eye(3), z, z, z, nan)
    for R in (2 * np.eye(3), np.diag([1.0, 1.0, -1.0]), np.full((3, 3), np.nan)):
        with pytest.raises(ValueError, match="not a rotation"):
            pim.predict(R, z, z, z, z)
    with pytest.raises(ValueError, match="non-finite p or v"):
        pim.predict(np.eye(3), nan, z, z, z)
    with pytest.raises(ValueError, match="bias"):
        previo.PreintegratedImu(PARAMS, bias_acc=[np.inf, 0, 0])


@pytest.mark.parametrize("dt", ["0.005", True, b"1", None, [0.005]])
def test_dt_must_be_a_number(dt):
    pim = previo.PreintegratedImu(PARAMS)
    with pytest.raises(TypeError, match="dt must be"):
        pim.integrate([0, 0, 9.81], [0, 0, 0], dt)
    if not isinstance(dt, list):
        with pytest.raises(TypeError, match="dt must be"):
            pim.integrate_batch(np.zeros((2, 3)), np.zeros((2, 3)), dt)
    with pytest.raises(TypeError, match="dt must be"):
        pim.integrate_batch(np.zeros((2, 3)), np.zeros((2, 3)), np.array(["0.005", "0.005"]))
    assert pim.delta_t == 0.0


def test_batch_equals_samples_and_scalar_dt():
    acc, gyro, dt = sequence()
    a = previo.PreintegratedImu(PARAMS, bias_acc=[0.1, 0, 0], bias_gyro=[0, 0.01, 0])
    b = previo.PreintegratedImu(PARAMS, bias_acc=[0.1, 0, 0], bias_gyro=[0, 0.01, 0])
    for k in range(len(dt)):
        a.integrate(acc[k], gyro[k], dt[k])
    b.integrate_batch(acc, gyro, dt)
    for name in ("delta_R", "delta_v", "delta_p", "covariance", "bias_jacobian"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    c = previo.PreintegratedImu(PARAMS)
    c.integrate_batch(acc, gyro, 0.005)
    assert c.delta_t == pytest.approx(0.005 * len(dt), rel=1e-14)
    # non-contiguous and float32 input converts
    d = previo.PreintegratedImu(PARAMS)
    d.integrate_batch(np.asfortranarray(acc).astype(np.float32), gyro[::1], 0.005)
    assert d.delta_t == pytest.approx(c.delta_t)


def test_shapes_and_types():
    pim = previo.PreintegratedImu(PARAMS)
    assert pim.delta_R.shape == (3, 3) and pim.delta_v.shape == (3,) and pim.delta_p.shape == (3,)
    assert pim.covariance.shape == (9, 9) and pim.bias_jacobian.shape == (9, 6) and pim.delta_t == 0.0
    dR, dv, dp = pim.corrected(np.zeros(3), np.zeros(3))
    assert dR.shape == (3, 3) and dv.shape == (3,) and dp.shape == (3,)
    R, p, v = pim.predict(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    assert R.shape == (3, 3)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        pim.integrate_batch(np.zeros((5, 2)), np.zeros((5, 3)), 0.005)
    with pytest.raises(ValueError, match="same number of rows"):
        pim.integrate_batch(np.zeros((5, 3)), np.zeros((4, 3)), 0.005)
    with pytest.raises(ValueError, match=r"shape \(N,\)"):
        pim.integrate_batch(np.zeros((5, 3)), np.zeros((5, 3)), np.full(4, 0.005))
    with pytest.raises(ValueError, match=r"acc must have shape \(3,\)"):
        pim.integrate(np.zeros(4), np.zeros(3), 0.005)
    with pytest.raises(AttributeError):
        pim.delta_t = 1.0  # read-only


@pytest.mark.parametrize("bad", ["dt0", "dtneg", "dtnan", "accnan", "gyroinf"])
def test_bad_input_raises_and_leaves_object_unchanged(bad):
    acc, gyro, dt = sequence(10)
    pim = previo.PreintegratedImu(PARAMS)
    pim.integrate_batch(acc[:5], gyro[:5], dt[:5])
    before = (pim.delta_t, pim.delta_p.copy(), pim.covariance.copy())
    acc2, gyro2, dt2 = acc[5:].copy(), gyro[5:].copy(), dt[5:].copy()
    {"dt0": lambda: dt2.__setitem__(3, 0.0), "dtneg": lambda: dt2.__setitem__(3, -0.005),
     "dtnan": lambda: dt2.__setitem__(3, np.nan), "accnan": lambda: acc2.__setitem__((3, 1), np.nan),
     "gyroinf": lambda: gyro2.__setitem__((3, 2), np.inf)}[bad]()
    with pytest.raises(ValueError, match="row 3"):
        pim.integrate_batch(acc2, gyro2, dt2)
    with pytest.raises(ValueError):
        pim.integrate(acc2[3], gyro2[3], dt2[3])
    assert pim.delta_t == before[0]
    np.testing.assert_array_equal(pim.delta_p, before[1])
    np.testing.assert_array_equal(pim.covariance, before[2])


def test_reset_keeps_or_sets_bias():
    acc, gyro, dt = sequence()
    pim = previo.PreintegratedImu(PARAMS, bias_acc=[0.1, 0.2, 0.3])
    pim.integrate_batch(acc, gyro, dt)
    pim.reset()
    assert pim.delta_t == 0.0 and np.all(pim.covariance == 0) and np.all(pim.delta_R == np.eye(3))
    np.testing.assert_array_equal(pim.bias_acc, [0.1, 0.2, 0.3])
    pim.reset(bias_gyro=[0.0, 0.0, 0.5])
    np.testing.assert_array_equal(pim.bias_gyro, [0, 0, 0.5])
    np.testing.assert_array_equal(pim.bias_acc, [0.1, 0.2, 0.3])


def test_imports_outside_source_tree_and_ships_stubs(tmp_path):
    out = subprocess.run([sys.executable, "-c", "import previo, previo._core as c; print(c.__file__)"],
                         cwd=tmp_path, capture_output=True, text=True, check=True)
    ext = pathlib.Path(out.stdout.strip())
    stub = ext.parent / "_core.pyi"
    assert stub.exists(), f"type stubs missing next to {ext}"
    text = stub.read_text()
    assert "class PreintegratedImu" in text and "def integrate_batch" in text
    assert (ext.parent / "py.typed").exists()
