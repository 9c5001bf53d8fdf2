"""Liu's three estimators on one simulated sequence (previo.liu): noise-free recovery, agreement of the
preintegrated MAP estimates with the naive full-rate MAP under noise, incremental vs one-off, Table 1 runner."""

import numpy as np
import pytest
from previo.experiments import liu_fig5, liu_table1
from previo.liu import (
    METHODS,
    dead_reckoning,
    make_sequence,
    solve_incremental,
    solve_one_off,
)
from previo.liu.estimators import BIAS_PRIOR


@pytest.fixture(scope="module")
def noise_free():
    return make_sequence(6, 10, seed=3, imu_noise=False, camera_noise=False)


# Noise-free: the naive VIN is exact for the zero-order-hold samples (eqs. 31-33 vanish at the truth) and
# reaches the truth to solver tolerance; the preintegrated ones are linearized at zero bias and keep the
# error of the first-order bias update (Liu 3.1, quadratic in |b| ~ 0.05): measured ~1e-7 m, 1e-6 m/s.
@pytest.mark.parametrize("method,tol_p,tol_r,tol_v", [("naive", 1e-9, 1e-10, 1e-8), ("euler", 1e-6, 1e-7, 1e-5),
                                                      ("manifold", 1e-6, 1e-7, 1e-5)])
def test_noise_free_recovers_truth(noise_free, method, tol_p, tol_r, tol_v):
    e = solve_one_off(noise_free, method)
    assert str(e.reports[0].status).endswith("CONVERGED"), e.reports[0]
    assert e.errors["position"] < tol_p and e.errors["rotation"] < tol_r and e.errors["velocity"] < tol_v, e.errors
    assert e.reports[0].final_cost < 1e-6 * e.reports[0].initial_cost


def test_dead_reckoning_is_the_truth_without_noise(noise_free):
    states = dead_reckoning(noise_free, noise_free.truth_state(0))
    assert len(states) == len(noise_free.dt) + 1
    assert max(np.linalg.norm(s.p - p) for s, p in zip(states, noise_free.p, strict=False)) < 1e-9


# With noise, away from gimbal lock: manifold and Euler MAP errors within 10% of the naive MAP error
# (the verification), on two seeds; measured ratios 0.97-1.02.
@pytest.mark.parametrize("seed", [1, 2])
def test_noisy_preintegration_matches_naive_map(seed):
    seq = make_sequence(10, 10, seed=seed)
    est = {m: solve_one_off(seq, m, init_biases="truth") for m in METHODS}
    for m, e in est.items():
        assert str(e.reports[0].status).endswith("CONVERGED"), (m, e.reports[0])
    for m in ("euler", "manifold"):
        for key in ("dX", "position"):
            ratio = est[m].errors[key] / est["naive"].errors[key]
            assert abs(ratio - 1.0) < 0.10, (m, key, ratio)
    # Euler and manifold preintegration carry the same information: their MAP estimates coincide closely.
    dp = max(np.linalg.norm(a.p - b.p) for a, b in zip(est["euler"].states, est["manifold"].states, strict=False))
    assert dp < 1e-4
    assert est["naive"].num_states == 91 and est["manifold"].num_states == 10


def test_incremental_reaches_the_one_off_map_on_a_short_sequence():
    seq = make_sequence(8, 10, seed=4)
    seen = []
    inc = solve_incremental(seq, "manifold", on_frame=lambda n, s: seen.append(n), bias_prior=BIAS_PRIOR)
    one = solve_one_off(seq, "manifold", bias_prior=BIAS_PRIOR)
    assert seen == list(range(2, 9))
    # Same minimum up to the landmarks' triangulation history: measured 0.2 mm apart for 8.5 mm errors.
    dp = max(np.linalg.norm(a.p - b.p) for a, b in zip(inc.states, one.states, strict=False))
    assert dp < 0.05 * one.errors["position"], (dp, one.errors)
    assert abs(inc.errors["position"] / one.errors["position"] - 1.0) < 0.05
    with pytest.raises(ValueError, match="method"):
        solve_incremental(seq, "naive")


def test_head_is_the_same_data():
    seq = make_sequence(6, 4, seed=0)
    h = seq.head(3)
    assert h.num_frames == 3 and len(h.dt) == 8 and len(h.p) == 9
    np.testing.assert_array_equal(h.acc, seq.acc[:8])
    np.testing.assert_array_equal(h.obs[2][1], seq.obs[2][1])
    with pytest.raises(ValueError, match="num_frames"):
        seq.head(7)


def test_bad_arguments():
    with pytest.raises(ValueError, match="num_frames"):
        make_sequence(1, 10)
    seq = make_sequence(3, 4, seed=0)
    with pytest.raises(ValueError, match="unknown method"):
        solve_one_off(seq, "lupton")
    with pytest.raises(ValueError, match="init_biases"):
        solve_one_off(seq, "manifold", init_biases="guess")


def test_table1_and_fig5_runners():
    rows = liu_table1.run_table([4], 5, seed=0, repeats=1, init_biases="truth", naive_max=None, log=lambda *a, **k: None)
    assert [r["method"] for r in rows] == list(METHODS)
    text = liu_table1.format_table(rows, 5)
    assert "naive / manifold time" in text and "dX manifold / naive" in text
    rows = liu_table1.run_table([4], 5, seed=0, repeats=1, init_biases="truth", naive_max=3, log=lambda *a, **k: None)
    assert rows[0]["skipped"] and not rows[1]["skipped"]
    dense = liu_table1.run_table([10], 5, seed=1, repeats=1, init_biases="truth", naive_max=None,
                                 log=lambda *a, **k: None, dense=True)
    sparse = liu_table1.run_table([10], 5, seed=1, repeats=1, init_biases="truth", naive_max=None,
                                  log=lambda *a, **k: None)
    for d, s in zip(dense, sparse, strict=False):  # the factorization changes the cost, not the estimate
        assert d["status"] == "CONVERGED" and s["status"] == "CONVERGED"
        assert abs(d["dX"] - s["dX"]) < 1e-6 * s["dX"]
    fig = liu_fig5.run_fig5([3, 5], 5, seed=0, method="manifold", log=lambda *a, **k: None)
    assert [r["frames"] for r in fig] == [3, 5]
    assert all(np.isfinite(r["incremental"]["position"]) and np.isfinite(r["one_off"]["position"]) for r in fig)
