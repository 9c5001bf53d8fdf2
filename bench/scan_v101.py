"""Back-end settings on real data: EuRoC V1_01 (EqVIO tracks, first 30 s, ../shared/data), standstill
initialization, fixed-lag smoother; ATE (SE(3), keyframe positions, 5.6-30 s) and CPU ms per keyframe
for each setting given as keyword arguments of previo.backend.Vio.

    python bench/scan_v101.py                                   # window 20, every 1st..8th frame
    python bench/scan_v101.py "window=15,keyframe_every=6" "pixel_sigma=1.0,keyframe_every=6"
    python bench/scan_v101.py "camera=camera"             # pixel noise through the distortion (Vio camera=)
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from previo import ImuParams
from previo.backend import Vio
from previo.init import standstill_init
from previo.datasets import load_track_file, read_euroc_groundtruth
from previo.eval.metrics import ate, load_trajectory

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data")
DEFAULTS = dict(pixel_sigma=0.5, window=20, keyframe_every=6)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("settings", nargs="*", help='keyword arguments of previo.backend.Vio, e.g. "window=15,keyframe_every=6"')
    specs = ap.parse_args(argv).settings or [f"keyframe_every={k}" for k in range(1, 9)]
    d = load_track_file(os.path.join(DATA, "eqvio", "V1_01_easy_first30s_tracks.csv"))
    params = ImuParams.from_yaml(os.path.join(DATA, "euroc", "V1_01_easy", "mav0", "imu0", "sensor.yaml"))
    gt = read_euroc_groundtruth(os.path.join(DATA, "groundtruth", "V1_01_easy.csv"))
    cal = d.calibration
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = cal.R_BC, cal.t_BC
    init = standstill_init(d.imu.t_ns, d.imu.acc, d.imu.gyro)
    ov = ate(load_trajectory(os.path.join(DATA, "peers", "openvins_V1_01_easy.txt")), gt, window=(5.6, 30.0)).rmse
    print(f"V1_01, ATE 5.6-30 s (OpenVINS: {ov * 100:.2f} cm); defaults {DEFAULTS}")
    for spec in specs:
        try:
            kw = {**DEFAULTS, **eval(f"dict({spec})", {"camera": cal.camera})}  # noqa: S307 (command-line kwargs)
        except Exception as e:  # noqa: BLE001 - a malformed setting: say which
            ap.error(f"setting {spec!r}: {e}")
        vio = Vio(params, T, focal=cal.camera.intrinsics[0], **kw)
        c0 = time.process_time()
        res = vio.run(d.imu.t_ns, d.imu.acc, d.imu.gyro, d.tracks, init.state, init.covariance)
        ms = (time.process_time() - c0) / len(res.t_ns) * 1e3
        e = ate(res.trajectory(), gt, align="se3", window=(5.6, 30.0)).rmse
        print(f"{spec:40s} ATE {e * 100:5.2f} cm  {ms:5.1f} ms/kf CPU  resets {res.resets}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
