"""Back-end benchmark: batch solve time, previo vs gtsam 4.3.0 LevenbergMarquardtOptimizer on the same
graph (same measurements, same initial values), with landmark variables (projection factors) and with
structureless / smart factors; fixed-lag update time per keyframe, against gtsam ISAM2 with projection
and with smart factors on the same keyframe stream. Simulated figure-eight
(previo.sim "figure-eight"), 60 s, 200 Hz IMU, 10 Hz keyframes (601), ~40 features per keyframe, 1 px.

Batch times are CPU times (time.process_time; the gtsam 4.3.0 wheel is single-threaded, no TBB), so a
loaded machine slows both sides alike; fixed-lag update times are wall times of each update (from the C++
smoother). The incremental smoothers run one after the other on the same stream, each update timed in
thread CPU (around isam.update and add_keyframe), which a loaded machine's preemptions do not count; the
first keyframe (ISAM2's priors, previo's initialize) is not counted. --converged adds each incremental graph's MAP: what a whole-run smoother converges to.

--reobserved gives every observation of one simulated point the same landmark id (the setting of the
issue's gtsam figures: points re-observed over the whole run, so co-visibility spans revisits), instead
of one landmark per feature track.

Run: python bench/bench_backend.py [--duration S] [--repeats N] [--reobserved] [--no-smart] [--no-batch]
[--converged] [--seed N]
(or `previo bench backend -- ARGS`; `python scripts/update_numbers.py incremental-isam2 incremental-reobserved`
rewrites the tables of the incremental rows)
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np
from previo import sim
from previo.sim.reobserved import one_id_per_point
from previo.backend import KeyframeState, SolverOptions, Vio, batch_problem, solve
from previo.backend import gtsam_reference as ref
from previo.datasets import Trajectory
from previo.geometry.rotations import quat_to_rot, rot_to_quat
from previo.eval.metrics import ate

P0 = np.diag([1e-6] * 6 + [1e-4] * 3 + [1e-4] * 3 + [1e-6] * 3)
# The batch starts from the fixed-lag estimates, near the minimum: little initial damping (the default
# 1e-4 suits poor starting points, e.g. the pipeline's in-motion initialization, and takes ~3x more steps).
BATCH = SolverOptions()
BATCH.initial_lambda = 1e-8
MIN_OBS_ISAM2 = 5  # a landmark enters ISAM2 at this many observations (fewer: indeterminant systems)


def _traj(xs, t):
    return Trajectory(t, np.array([x.p for x in xs]), rot_to_quat(np.array([x.R for x in xs])))


def _rms_distance(xs, ys) -> float:
    """RMS distance [m] between the positions of two keyframe state lists (no alignment: the same graph)."""
    d = np.array([x.p for x in xs]) - np.array([y.p for y in ys])
    return float(np.sqrt((d**2).sum(axis=1).mean()))


class Isam2Run:
    """gtsam ISAM2 (Cholesky, relinearize threshold 0.1) on the keyframe stream, one update per keyframe
    (`update(k)`, k = 0, 1, ...). vision="projection": a landmark enters (with its point from `landmarks`
    and its earlier observations) at its MIN_OBS_ISAM2-th observation. vision="smart": a smart factor
    enters then with the same observations, and at each later observation it is removed and replaced by
    one with all observations, in the same update (as Kimera-VIO does; adding to the factor in place and
    declaring the new key in ISAM2UpdateParams.newAffectedKeys made ISAM2 fail with an indeterminant
    system on this stream, with every degeneracy mode)."""

    def __init__(self, params, T, imu, tracks, init, landmarks, keyframe_every=2, vision="projection"):
        import gtsam
        from previo.backend.keyframes import ImuStream, frames_of

        self.g, self.params, self.init, self.landmarks, self.vision = gtsam, params, init, landmarks, vision
        self.stream = ImuStream(imu.t_ns, imu.acc, imu.gyro)
        self.frames = [f for f in frames_of(tracks)[::keyframe_every] if self.stream.t[0] <= f[0] <= self.stream.t[-1]]
        ip = gtsam.ISAM2Params()
        ip.setRelinearizeThreshold(0.1)
        ip.relinearizeSkip = 1
        self.isam = gtsam.ISAM2(ip)
        self.K = gtsam.Cal3_S2(1.0, 1.0, 0.0, 0.0, 0.0)
        self.bps = gtsam.Pose3(gtsam.Rot3(T[:3, :3]), T[:3, 3])
        self.noise = gtsam.noiseModel.Isotropic.Sigma(2, 1 / 458.0)
        self.sp = gtsam.SmartProjectionParams()
        self.sp.setDegeneracyMode(gtsam.DegeneracyMode.ZERO_ON_DEGENERACY)
        self.pp = ref.pim_params(params)
        self.seen, self.added = {}, {}  # added: landmark id -> its smart factor's index in ISAM2 (None: a point)

    def update(self, k: int) -> float:
        """Adds keyframe k; returns the thread CPU seconds of isam.update."""
        gtsam, init, frames = self.g, self.init, self.frames
        X, V, B, L = gtsam.symbol_shorthand.X, gtsam.symbol_shorthand.V, gtsam.symbol_shorthand.B, gtsam.symbol_shorthand.L
        t, ids, uv = frames[k]
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        x = init[k]
        values.insert(X(k), gtsam.Pose3(gtsam.Rot3(x.R), x.p))
        values.insert(V(k), np.asarray(x.v))
        values.insert(B(k), gtsam.imuBias.ConstantBias(x.bias_acc, x.bias_gyro))
        if k == 0:
            graph.add(gtsam.PriorFactorPose3(X(0), gtsam.Pose3(gtsam.Rot3(x.R), x.p), gtsam.noiseModel.Gaussian.Covariance(P0[:6, :6])))
            graph.add(gtsam.PriorFactorVector(V(0), np.asarray(x.v), gtsam.noiseModel.Gaussian.Covariance(P0[6:9, 6:9])))
            graph.add(gtsam.PriorFactorConstantBias(B(0), gtsam.imuBias.ConstantBias(x.bias_acc, x.bias_gyro),
                                                    gtsam.noiseModel.Gaussian.Covariance(P0[9:, 9:])))
        else:
            xi = init[k - 1]
            acc, gyro, dt = self.stream.samples(frames[k - 1][0], t)
            pim = gtsam.PreintegratedImuMeasurements(self.pp, gtsam.imuBias.ConstantBias(xi.bias_acc, xi.bias_gyro))
            for a, w, h in zip(acc, gyro, dt):
                pim.integrateMeasurement(a, w, h)
            graph.add(gtsam.ImuFactor(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), pim))
            sg = np.r_[[self.params.accel_random_walk * np.sqrt(dt.sum())] * 3, [self.params.gyro_random_walk * np.sqrt(dt.sum())] * 3]
            graph.add(gtsam.BetweenFactorConstantBias(B(k - 1), B(k), gtsam.imuBias.ConstantBias(),
                                                      gtsam.noiseModel.Diagonal.Sigmas(sg)))
        removed, new_smart = [], []
        seen, added, projection = self.seen, self.added, self.vision == "projection"
        for lid, z in zip(ids, uv):
            lid = int(lid)
            if lid not in self.landmarks:
                continue
            seen.setdefault(lid, []).append((k, z))
            if lid in added and projection:
                graph.add(gtsam.GenericProjectionFactorCal3_S2(z, self.noise, X(k), L(lid), self.K, self.bps))
            elif lid in added:  # replaced by a smart factor with all observations (Kimera-VIO's way)
                removed.append(added[lid])
                new_smart.append((lid, self._smart(seen[lid]), graph.size()))
                graph.add(new_smart[-1][1])
            elif len(seen[lid]) >= MIN_OBS_ISAM2 and projection:
                added[lid] = None
                values.insert(L(lid), np.asarray(self.landmarks[lid]))
                for kk, zz in seen[lid]:
                    graph.add(gtsam.GenericProjectionFactorCal3_S2(zz, self.noise, X(kk), L(lid), self.K, self.bps))
            elif len(seen[lid]) >= MIN_OBS_ISAM2:
                new_smart.append((lid, self._smart(seen[lid]), graph.size()))
                graph.add(new_smart[-1][1])
        t0 = time.thread_time()
        res = self.isam.update(graph, values, removed)
        dt = time.thread_time() - t0
        if new_smart:
            indices = res.getNewFactorsIndices()
            for lid, _, pos in new_smart:
                added[lid] = indices[pos]
        return dt

    def _smart(self, obs):
        f = self.g.SmartProjectionPoseFactorCal3_S2(self.noise, self.K, self.bps, self.sp)
        for kk, zz in obs:
            f.add(zz, self.g.symbol_shorthand.X(kk))
        return f

    def estimate(self):
        """The keyframe states after the last update."""
        return ref.states_from_values(self.isam.calculateEstimate(), len(self.frames))

    def converged(self):
        """The MAP of ISAM2's own graph: gtsam's Levenberg-Marquardt on the factors ISAM2 holds, from its
        estimate after the last update."""
        held, graph = self.isam.getFactorsUnsafe(), self.g.NonlinearFactorGraph()
        for j in range(held.size()):
            if held.exists(j):
                graph.add(held.at(j))
        out = self.g.LevenbergMarquardtOptimizer(graph, self.isam.calculateEstimate(), self.g.LevenbergMarquardtParams()).optimize()
        return ref.states_from_values(out, len(self.frames))


class PrevioRun:
    """previo's IncrementalSmoother (the Bayes tree, docs/incremental_smoothing.md) on the same keyframe
    stream as Isam2Run, from the same first state and prior, one update per keyframe (`update(k)`; k = 0
    initializes)."""

    def __init__(self, params, T, imu, tracks, x0, P0, keyframe_every=2, model="landmark", options=None):
        from previo.backend import IncrementalOptions, IncrementalSmoother, vision_options
        from previo.backend.keyframes import ImuStream, frames_of

        self.params, self.x0, self.P0 = params, x0, P0
        self.stream = ImuStream(imu.t_ns, imu.acc, imu.gyro)
        self.frames = [f for f in frames_of(tracks)[::keyframe_every] if self.stream.t[0] <= f[0] <= self.stream.t[-1]]
        self.s = IncrementalSmoother(vision_options(T, 1 / 458.0, model, "none"), options or IncrementalOptions())

    def update(self, k: int) -> float:
        """Adds keyframe k; returns the thread CPU seconds of add_keyframe (0 for the first)."""
        t, ids, uv = self.frames[k]
        if k == 0:
            self.s.initialize(t * 1e-9, self.x0, self.P0, ids, uv)
            return 0.0
        x = self.s.latest.x
        pim = self.stream.preintegrate(self.params, self.frames[k - 1][0], t, x.bias_acc, x.bias_gyro)
        t0 = time.thread_time()
        self.s.add_keyframe(t * 1e-9, pim, ids, uv)
        return time.thread_time() - t0


def incremental_stream(params, T, imu, tracks, x0, P0, keyframe_every=2, model="landmark", options=None):
    """PrevioRun over the whole stream. Returns the update times [s] (thread CPU of each add_keyframe after
    the first keyframe), the final (smoothed) and the causal keyframe states, and the smoother."""
    run = PrevioRun(params, T, imu, tracks, x0, P0, keyframe_every, model, options)
    times = np.array([run.update(k) for k in range(len(run.frames))][1:])
    return times, [h.x for h in run.s.history()], [h.x for h in run.s.causal_history()], run.s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scenario", default="figure-eight")
    ap.add_argument("--no-smart", action="store_true", help="skip gtsam smart factors")
    ap.add_argument("--reobserved", action="store_true", help="one landmark per simulated point, not per track")
    ap.add_argument("--no-batch", action="store_true", help="skip the batch solves (the incremental table only)")
    ap.add_argument("--converged", action="store_true",
                    help="also each incremental smoother's graph solved to convergence (its MAP): gtsam LM on the "
                         "factors ISAM2 holds, from its final estimate; previo's converge()")
    ap.add_argument("--seed", type=int, default=0, help="the simulation's seed")
    args = ap.parse_args(argv)
    import gtsam

    sc = sim.scenario(args.scenario, seed=args.seed, duration=args.duration)
    sc = dataclasses.replace(sc, vision=dataclasses.replace(sc.vision, max_features=40, outlier_fraction=0.0))
    d = sim.simulate(sc)
    if args.reobserved:
        d.tracks = one_id_per_point(d.tracks, d.landmarks, sc.landmarks)
    gt, imu = d.ground_truth, d.imu
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = d.calibration.R_BC, d.calibration.t_BC
    x0 = KeyframeState(quat_to_rot(gt.q[0]), gt.p[0], gt.v[0], gt.b_a[0], gt.b_g[0])
    params = d.calibration.imu

    print(f"{args.scenario}, {args.duration:.0f} s, keyframes at 10 Hz, {d.tracks.num_observations} observations, "
          f"{len(np.unique(d.tracks.track_id))} landmark ids" + (" (re-observed points)" if args.reobserved else ""))
    rows = []
    fl = []
    for _ in range(args.repeats):
        res = Vio(params, T, loss="none", keyframe_every=2).run(imu.t_ns, imu.acc, imu.gyro, d.tracks, x0, P0)
        fl.append(res)
    ut = np.concatenate([r.update_time_s[1:] for r in fl])
    fl_ate = ate(fl[0].trajectory(), gt).rmse
    init = fl[0].causal_states
    print(f"\nfixed-lag (window 10, structureless): {len(init)} keyframes, update median {np.median(ut) * 1e3:.2f} ms, "
          f"p95 {np.percentile(ut, 95) * 1e3:.2f} ms, ATE {fl_ate * 100:.2f} cm (causal {ate(fl[0].trajectory(True), gt).rmse * 100:.2f} cm)")

    p, t_kf = batch_problem(params, T, imu.t_ns, imu.acc, imu.gyro, d.tracks, init, P0, model="landmark",
                            loss="none", keyframe_every=2)
    print(f"\nincremental smoothing over the whole run, per update (thread CPU ms) on the same keyframe stream; final ATE: "
          f"the estimate after the last update; causal: each keyframe right after its own update")
    print(f"{'smoother':<34} {'median':>7} {'p95':>7} {'total s':>8} {'final cm':>9} {'causal cm':>9} {'ratio med':>9} {'p95':>5}")
    for vision, model in (("projection", "landmark"), ("smart", "structureless")):
        if vision == "smart" and args.no_smart:
            continue
        # One after the other, each with the caches to itself (in lockstep, keyframe by keyframe, each
        # update found the other's data in the caches: +0.4-0.6 ms of CPU on previo's 0.75 ms median).
        runs = [Isam2Run(params, T, imu, d.tracks, init, p.triangulate_landmarks(), vision=vision),
                PrevioRun(params, T, imu, d.tracks, x0, P0, model=model)]
        times: list[list[float]] = [[], []]
        failed = None
        for j, r in enumerate(runs):
            for k in range(len(runs[1].frames)):
                try:
                    dt = r.update(k)
                except RuntimeError as e:  # gtsam's "indeterminant linear system"
                    failed = str(e)
                    break
                if k > 0:
                    times[j].append(dt)
        it, ot = np.array(times[0]), np.array(times[1])
        hist, causal = [h.x for h in runs[1].s.history()], [h.x for h in runs[1].s.causal_history()]
        if failed:
            print(f"{'gtsam ISAM2, ' + vision + ' factors':<34} failed: {failed}")
        else:
            g_ate = ate(_traj(runs[0].estimate(), t_kf), gt).rmse
            print(f"{'gtsam ISAM2, ' + vision + ' factors':<34} {np.median(it) * 1e3:7.2f} {np.percentile(it, 95) * 1e3:7.2f} "
                  f"{it.sum():8.2f} {g_ate * 100:9.3f} {'':>9}")
        ratio = "" if failed else f"{np.median(it) / np.median(ot):8.2f}x {np.percentile(it, 95) / np.percentile(ot, 95):5.2f}x"
        print(f"{'previo IncrementalSmoother, ' + model:<34} {np.median(ot) * 1e3:7.2f} {np.percentile(ot, 95) * 1e3:7.2f} "
              f"{ot.sum():8.2f} {ate(_traj(hist, t_kf), gt).rmse * 100:9.3f} {ate(_traj(causal, t_kf), gt).rmse * 100:9.3f} {ratio}")
        if args.converged and not failed:
            runs[1].s.converge()
            conv, g_final, g_conv = [h.x for h in runs[1].s.history()], runs[0].estimate(), runs[0].converged()
            print(f"converged {vision}/{model}: ISAM2 {ate(_traj(g_conv, t_kf), gt).rmse * 100:.3f} cm, "
                  f"previo {ate(_traj(conv, t_kf), gt).rmse * 100:.3f} cm")
            print(f"final estimate to its graph's MAP {vision}/{model} (RMS over keyframe positions): "
                  f"ISAM2 {_rms_distance(g_final, g_conv) * 100:.3f} cm, previo {_rms_distance(hist, conv) * 100:.3f} cm")

    for model, vision in (("landmark", "projection"), ("structureless", "smart")):
        if (vision == "smart" and args.no_smart) or args.no_batch:
            continue
        lms = (batch_problem(params, T, imu.t_ns, imu.acc, imu.gyro, d.tracks, init, P0, model="landmark", loss="none",
                             keyframe_every=2)[0].triangulate_landmarks() if vision == "projection" else None)
        graph, values = ref.build_graph(params, T, imu.t_ns, imu.acc, imu.gyro, d.tracks, init, P0, 1 / 458.0,
                                        vision=vision, landmarks=lms, keyframe_every=2)
        ours_t, g_t = [], []
        for _ in range(args.repeats):  # alternated, so that a load change hits both sides alike
            p, t_kf = batch_problem(params, T, imu.t_ns, imu.acc, imu.gyro, d.tracks, init, P0, model=model,
                                    loss="none", keyframe_every=2)
            if vision == "projection":
                p.triangulate_landmarks()  # the initial points gtsam is given (structureless: part of the solve)
            t0 = time.process_time()
            rep = solve(p, BATCH)
            ours_t.append(time.process_time() - t0)
            t0 = time.process_time()
            opt = gtsam.LevenbergMarquardtOptimizer(graph, values, gtsam.LevenbergMarquardtParams())
            out = opt.optimize()
            g_t.append(time.process_time() - t0)
        ours_ate = ate(_traj(p.states, t_kf), gt).rmse
        g_ate = ate(_traj(ref.states_from_values(out, len(init)), t_kf), gt).rmse
        ratio = statistics.median(g / o for g, o in zip(g_t, ours_t))
        rows.append((model, vision, statistics.median(ours_t), rep.iterations, ours_ate, statistics.median(g_t),
                     opt.iterations(), g_ate, ratio))

    if args.no_batch:
        return 0
    print(f"\nbatch solve (CPU seconds, medians of {args.repeats} alternated runs; same graph, same initial values;"
          " speed-up: median of the per-run ratios)")
    print(f"{'previo model':<14} {'gtsam factors':<13} {'previo s':>9} {'its':>4} {'ATE cm':>7} {'gtsam s':>8} {'its':>4} "
          f"{'ATE cm':>7} {'speed-up':>8}")
    for m, v, t, it, a, gt_, git, ga, ratio in rows:
        print(f"{m:<14} {v:<13} {t:9.3f} {it:4d} {a * 100:7.3f} {gt_:8.3f} {git:4d} {ga * 100:7.3f} {ratio:7.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
