"""Preintegration speed: previo (C++ loop, integrate_batch, per-sample from Python) beside gtsam 4.3.0
(per sample from Python; its compiled batch loop is not exposed by the PyPI wheel), in one process.

    python bench/bench_preintegration.py        (or: previo bench preintegration)

Every row integrates the same 200-sample random sequence (rates ~1.7 rad/s, dt 5 ms) with the full
covariance and bias Jacobians; medians of 9 repeats of CPU time; ratio = row / previo integrate_batch(200)."""

from __future__ import annotations

import pathlib
import re
import subprocess
import time

import numpy as np

import previo
from previo import _core

SG, SA = 1.6968e-4, 2.0e-3
REPO = pathlib.Path(__file__).resolve().parents[1]


def median_ns_per_sample(fn, n_samples, repeats=9, min_time=0.2):
    """Median over repeats of the process CPU time per sample (CPU time, not wall time: the machines
    are shared; every row is single-threaded)."""
    clock = time.process_time
    loops = 1
    while True:  # calibrate the loop count to ~min_time per repeat
        t0 = clock()
        for _ in range(loops):
            fn()
        if clock() - t0 > min_time / 4:
            break
        loops *= 2
    loops = max(1, int(loops * min_time / max(clock() - t0, 1e-9) * 4) // 4)
    out = []
    for _ in range(repeats):
        t0 = clock()
        for _ in range(loops):
            fn()
        out.append((clock() - t0) / (loops * n_samples) * 1e9)
    return float(np.median(out))


def cpp_loop_ns():
    for cand in (REPO / "build/wheel/cpp/preintegration_bench",):
        if cand.exists():
            out = subprocess.run([str(cand), "200", "5000"], capture_output=True, text=True, check=True).stdout
            return float(re.search(r"median ([0-9.]+) ns", out).group(1))
    return None


def main() -> None:
    rng = np.random.default_rng(0)
    n = 200
    acc = rng.normal(size=(n, 3)) + [0, 0, 9.81]
    gyro = rng.normal(size=(n, 3))
    dt = 0.005
    params = previo.ImuParams(SG, SA, 1.9393e-5, 3.0e-3)
    rows = []

    pim = previo.PreintegratedImu(params)
    core = _core.PreintegratedImu(params)

    def batch():
        pim.reset()
        pim.integrate_batch(acc, gyro, dt)

    big_acc, big_gyro = np.tile(acc, (100, 1)), np.tile(gyro, (100, 1))

    def batch_big():
        core.reset()
        core.integrate_batch(big_acc, big_gyro, dt)

    def per_sample_core():
        core.reset()
        for k in range(n):
            core.integrate(acc[k], gyro[k], dt)

    def per_sample():
        pim.reset()
        for k in range(n):
            pim.integrate(acc[k], gyro[k], dt)

    import gtsam

    gp = gtsam.PreintegrationParams.MakeSharedU(9.81)
    gp.setGyroscopeCovariance(SG**2 * np.eye(3))
    gp.setAccelerometerCovariance(SA**2 * np.eye(3))
    gp.setIntegrationCovariance(np.zeros((3, 3)))
    gman = gtsam.PreintegratedImuMeasurementsManifold(gp)
    gtan = gtsam.PreintegratedImuMeasurements(gp)

    def gtsam_loop(g):
        def run():
            g.resetIntegration()
            for k in range(n):
                g.integrateMeasurement(acc[k], gyro[k], dt)
        return run

    base = median_ns_per_sample(batch, n)
    cpp = cpp_loop_ns()
    if cpp is not None:
        rows.append(("previo C++ loop (bench/preintegration_bench.cc)", cpp))
    rows.append(("previo integrate_batch, 200 samples", base))
    rows.append(("previo integrate_batch, 20000 samples", median_ns_per_sample(batch_big, 100 * n)))
    rows.append(("previo integrate() per sample from Python", median_ns_per_sample(per_sample, n)))
    rows.append(("previo._core integrate() per sample from Python", median_ns_per_sample(per_sample_core, n)))
    rows.append(("gtsam Manifold integrateMeasurement from Python", median_ns_per_sample(gtsam_loop(gman), n)))
    rows.append(("gtsam tangent integrateMeasurement from Python", median_ns_per_sample(gtsam_loop(gtan), n)))

    print(f"{'method':52s} {'ns/sample':>10s} {'ratio':>7s}")
    for name, ns in rows:
        print(f"{name:52s} {ns:10.1f} {ns / base:7.2f}")
    if cpp is None:
        print("(C++ loop not built: run scripts/test.sh, which builds build/wheel/cpp/preintegration_bench)")
    else:
        print(f"integrate_batch(200) / C++ loop = {base / cpp:.2f} (target <= 1.5)")


if __name__ == "__main__":
    main()
