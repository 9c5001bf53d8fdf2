"""The best online estimate these measurements allow: at every keyframe, the MAP of the whole history up
to it (a full smoother's latest state, the causal optimum), against the fixed-lag smoother's online
estimate and its final one, at the keyframes of one `previo run` (docs/backend.md, "The online estimate").

    python bench/online_bound.py [DATASET] [--window A B] [--every K]

DATASET: a track file or EuRoC folder with ground truth (default: the V1_01 track file in
../shared/data). Same keyframes, factors, noise model and zero-velocity keyframes as the run.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

from previo._core import PriorFactor, SolverOptions, solve
from previo.backend import batch_problem
from previo.init.standstill import detect_standstill, standstill_init
from previo.datasets.trajectory import Trajectory
from previo.geometry.rotations import rot_to_quat
from previo.eval.metrics import ate, load_trajectory
from previo.pipeline.config import PipelineConfig
from previo.pipeline.inputs import frame_source, open_dataset
from previo.pipeline.runner import Pipeline

DEFAULT = pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eqvio" / "V1_01_easy_first30s_tracks.csv"
V101_GT = DEFAULT.parents[1] / "groundtruth" / "V1_01_easy.csv"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", nargs="?", default=str(DEFAULT))
    ap.add_argument("--groundtruth", default=None, help="default: the dataset's, or V1_01's for the V1_01 track file")
    ap.add_argument("--window", nargs=2, type=float, default=None, metavar=("A", "B"),
                    help="ATE window [s after the first reference stamp] (default: 5.6 30 for V1_01, else all)")
    ap.add_argument("--every", type=int, default=1, help="solve the history at every k-th keyframe (default 1)")
    a = ap.parse_args(argv)
    run = open_dataset(a.dataset, groundtruth=a.groundtruth)
    gt_path = a.groundtruth or run.groundtruth or (str(V101_GT) if "V1_01" in a.dataset else None)
    if gt_path is None:
        sys.exit(f"{a.dataset}: no ground truth; give --groundtruth")
    window = tuple(a.window) if a.window else ((5.6, 30.0) if "V1_01" in a.dataset else None)
    cfg = PipelineConfig()
    ds = run.dataset
    pipe = Pipeline(ds.imu, ds.calibration, run.imu_params, cfg)
    kf_frames = []
    _, source = frame_source(run, cfg, pipe.bias_gyro)
    result = pipe.run(source, on_estimate=None)
    if len(result.segments) != 1 or not result.segments[0].method.endswith("standstill"):
        sys.exit("online_bound: needs one segment started at a standstill")
    seg = result.segments[0]
    kf_t = set(seg.keyframe_t_ns)
    _, source = frame_source(run, cfg, pipe.bias_gyro)
    kf_frames = [(f.t_ns, f.ids, f.xn) for f in source if f.t_ns in kf_t]
    onset = [e["t_ns"] for e in result.events if e["kind"] == "motion_onset"]
    still_until = onset[0] - int(cfg.tracking.onset_lookback_s * 1e9) if onset else None

    # The run's first keyframe prior (pipeline/runner.py, standstill start).
    ini, t0 = cfg.init, kf_frames[0][0]
    sel = ds.imu.t_ns >= t0
    t_end = detect_standstill(ds.imu.t_ns[sel], ds.imu.acc[sel], ds.imu.gyro[sel], ini.standstill_window_s,
                              ini.standstill_gyro_dev, ini.standstill_acc_dev)
    P0 = standstill_init(ds.imu.t_ns[sel], ds.imu.acc[sel], ds.imu.gyro[sel], t_end, run.imu_params.gravity,
                         sigma_yaw=ini.sigma_yaw, sigma_pos=ini.sigma_pos, sigma_vel=ini.sigma_vel,
                         sigma_acc_bias=ini.sigma_acc_bias).covariance
    b = cfg.backend
    focal = float(ds.calibration.camera.intrinsics[0])
    opts = SolverOptions()
    opts.max_iterations = 20
    best = []
    for k in range(len(kf_frames)):
        if k % a.every and k != len(kf_frames) - 1:
            continue
        init = (best[-1][2] if best else []) + seg.causal[len(best[-1][2]) if best else 0:k + 1]
        p, _ = batch_problem(run.imu_params, ds.calibration.T_BC, ds.imu.t_ns, ds.imu.acc, ds.imu.gyro,
                             kf_frames[:k + 1], init, P0, b.pixel_sigma, focal, b.model, b.loss, b.loss_threshold,
                             camera=ds.calibration.camera)
        for i, (t, _, _) in enumerate(kf_frames[:k + 1]):
            if i > 0 and still_until is not None and t < still_until:
                p.add_factor(PriorFactor.velocity(i, init[i], cfg.tracking.zero_velocity_sigma))
        solve(p, opts)
        states = [p.state(i) for i in range(k + 1)]
        best.append((kf_frames[k][0], states[-1], states))
    ref = load_trajectory(gt_path)

    def traj(t, xs):
        return Trajectory(np.array(t, np.int64), np.array([x.p for x in xs]), rot_to_quat(np.array([x.R for x in xs])))

    t_best = [t for t, _, _ in best]
    rows = [("causal MAP of the whole history (best online)", traj(t_best, [x for _, x, _ in best])),
            ("fixed-lag online (trajectory_causal at keyframes)",
             traj(t_best, [seg.causal[seg.keyframe_t_ns.index(t)] for t in t_best])),
            ("fixed-lag final (trajectory.txt at keyframes)",
             traj(t_best, [seg.smoothed[seg.keyframe_t_ns.index(t)] for t in t_best])),
            ("whole-run MAP (smoothed over everything)", traj(t_best, [best[-1][2][seg.keyframe_t_ns.index(t)]
                                                                    for t in t_best]))]
    print(f"{a.dataset}: {len(kf_frames)} keyframes, ATE (se3) over {window or 'all'} s at the keyframes")
    print("| estimate | rmse [cm] | max [cm] |\n| --- | ---: | ---: |")
    for name, tr in rows:
        r = ate(tr, ref, "se3", window)
        print(f"| {name} | {r.rmse * 100:.2f} | {r.max * 100:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
