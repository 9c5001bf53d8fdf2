"""Euler-angle (Liu Algorithms 1-3) vs manifold (Forster) preintegration speed, in one process.

    python bench/bench_euler_preintegration.py

Both integrate the same 200-sample random sequence (rates ~1 rad/s, dt 5 ms) with covariance and bias
Jacobians through integrate_batch (C++ loop); median of 9 repeats of the process CPU time per sample;
ratio = row / manifold."""

from __future__ import annotations

import time

import numpy as np
import previo
from previo.liu import EulerPreintegratedImu

PARAMS = previo.ImuParams(1.6968e-4, 2.0e-3, 1.9393e-5, 3.0e-3)


def median_ns_per_sample(make, acc, gyro, dt, repeats=9, loops=200):
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(loops):
            make().integrate_batch(acc, gyro, dt)
        times.append((time.process_time() - t0) / (loops * len(dt)) * 1e9)
    return float(np.median(times))


def main() -> None:
    r = np.random.default_rng(0)
    n = 200
    acc = r.normal(0, 2, (n, 3)) + [0, 0, 9.81]
    gyro = r.normal(0, 1, (n, 3))
    dt = np.full(n, 0.005)
    rows = [("manifold (PreintegratedImu)", median_ns_per_sample(lambda: previo.PreintegratedImu(PARAMS), acc, gyro, dt)),
            ("Euler (EulerPreintegratedImu)", median_ns_per_sample(lambda: EulerPreintegratedImu(PARAMS), acc, gyro, dt))]
    print(f"{'method':<32} {'ns/sample':>10} {'ratio':>7}")
    for name, ns in rows:
        print(f"{name:<32} {ns:>10.0f} {ns / rows[0][1]:>7.2f}")


if __name__ == "__main__":
    main()
