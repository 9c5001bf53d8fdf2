"""The same MAP problem built in gtsam 4.3.0 (test and benchmark reference only; gtsam is not a runtime
dependency): ImuFactor (PreintegratedImuMeasurements) + BetweenFactorConstantBias, priors, and either
GenericProjectionFactorCal3_S2 with landmark variables or SmartProjectionPoseFactorCal3_S2, on normalized
measurements (K = identity) with body_P_sensor = T_BC."""

from __future__ import annotations

import numpy as np

from previo.backend.keyframes import ImuStream, frames_of


def _gtsam():
    try:
        import gtsam
    except ImportError as e:  # pragma: no cover - the test extras install gtsam
        raise RuntimeError("gtsam is needed for the reference graph: pip install gtsam") from e
    return gtsam


def pim_params(imu_params):
    g = _gtsam()
    p = g.PreintegrationParams.MakeSharedU(imu_params.gravity)
    p.setAccelerometerCovariance(imu_params.accel_noise_density**2 * np.eye(3))
    p.setGyroscopeCovariance(imu_params.gyro_noise_density**2 * np.eye(3))
    p.setIntegrationCovariance(1e-12 * np.eye(3))
    return p


def build_graph(imu_params, T_BC, imu_t_ns, imu_acc, imu_gyro, tracks, initial: list, P0: np.ndarray,
                sigma: float, vision: str = "projection", landmarks: dict | None = None, loss_threshold: float | None = None,
                keyframe_every: int = 1):
    """(graph, values) over keyframes X(k), V(k), B(k) (and L(id) for vision="projection", initialized
    from `landmarks`: id -> point; observations of other ids are left out). vision="smart" uses smart
    factors (no landmark variables), vision="none" only IMU. loss_threshold: Cauchy threshold in sigmas
    (projection factors only), None for none."""
    g = _gtsam()
    X, V, B, L = g.symbol_shorthand.X, g.symbol_shorthand.V, g.symbol_shorthand.B, g.symbol_shorthand.L
    imu = ImuStream(imu_t_ns, imu_acc, imu_gyro)
    frames = [f for f in frames_of(tracks)[::keyframe_every] if imu.t[0] <= f[0] <= imu.t[-1]]
    graph, values = g.NonlinearFactorGraph(), g.Values()
    params = pim_params(imu_params)
    for k, x in enumerate(initial):
        values.insert(X(k), g.Pose3(g.Rot3(x.R), x.p))
        values.insert(V(k), np.asarray(x.v))
        values.insert(B(k), g.imuBias.ConstantBias(x.bias_acc, x.bias_gyro))
    x0 = initial[0]
    P0 = np.asarray(P0, float)
    graph.add(g.PriorFactorPose3(X(0), g.Pose3(g.Rot3(x0.R), x0.p), g.noiseModel.Gaussian.Covariance(P0[:6, :6])))
    graph.add(g.PriorFactorVector(V(0), np.asarray(x0.v), g.noiseModel.Gaussian.Covariance(P0[6:9, 6:9])))
    graph.add(g.PriorFactorConstantBias(B(0), g.imuBias.ConstantBias(x0.bias_acc, x0.bias_gyro),
                                        g.noiseModel.Gaussian.Covariance(P0[9:, 9:])))
    for k in range(1, len(frames)):
        xi = initial[k - 1]
        acc, gyro, dt = imu.samples(frames[k - 1][0], frames[k][0])
        pim = g.PreintegratedImuMeasurements(params, g.imuBias.ConstantBias(xi.bias_acc, xi.bias_gyro))
        for a, w, d in zip(acc, gyro, dt):
            pim.integrateMeasurement(a, w, d)
        graph.add(g.ImuFactor(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), pim))
        T = dt.sum()
        s = np.r_[[imu_params.accel_random_walk * np.sqrt(T)] * 3, [imu_params.gyro_random_walk * np.sqrt(T)] * 3]
        graph.add(g.BetweenFactorConstantBias(B(k - 1), B(k), g.imuBias.ConstantBias(), g.noiseModel.Diagonal.Sigmas(s)))
    if vision == "none":
        return graph, values
    K = g.Cal3_S2(1.0, 1.0, 0.0, 0.0, 0.0)
    T = np.asarray(T_BC, float)
    body_P_sensor = g.Pose3(g.Rot3(T[:3, :3]), T[:3, 3])
    noise = g.noiseModel.Isotropic.Sigma(2, sigma)
    if vision == "projection":
        if landmarks is None:
            raise ValueError("build_graph: vision='projection' needs initial landmark points")
        if loss_threshold is not None:
            noise = g.noiseModel.Robust.Create(g.noiseModel.mEstimator.Cauchy.Create(loss_threshold), noise)
        for lid, p in landmarks.items():
            values.insert(L(lid), np.asarray(p, float))
        for k, (_, ids, uv) in enumerate(frames):
            for lid, z in zip(ids, uv):
                if int(lid) in landmarks:
                    graph.add(g.GenericProjectionFactorCal3_S2(z, noise, X(k), L(int(lid)), K, body_P_sensor))
        return graph, values
    if vision == "smart":
        sp = g.SmartProjectionParams()
        sp.setDegeneracyMode(g.DegeneracyMode.ZERO_ON_DEGENERACY)
        smart: dict = {}
        for k, (_, ids, uv) in enumerate(frames):
            for lid, z in zip(ids, uv):
                f = smart.get(int(lid))
                if f is None:
                    f = smart[int(lid)] = g.SmartProjectionPoseFactorCal3_S2(noise, K, body_P_sensor, sp)
                f.add(z, X(k))
        for f in smart.values():
            graph.add(f)
        return graph, values
    raise ValueError(f"build_graph: vision must be 'projection', 'smart' or 'none', got '{vision}'")


def states_from_values(values, n: int) -> list:
    """KeyframeState list from gtsam Values X(k), V(k), B(k)."""
    from previo._core import KeyframeState

    g = _gtsam()
    X, V, B = g.symbol_shorthand.X, g.symbol_shorthand.V, g.symbol_shorthand.B
    out = []
    for k in range(n):
        pose = values.atPose3(X(k))
        b = values.atConstantBias(B(k))
        out.append(KeyframeState(pose.rotation().matrix(), pose.translation(), values.atVector(V(k)),
                                 b.accelerometer(), b.gyroscope()))
    return out
