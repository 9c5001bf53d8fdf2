"""Shared pieces of the Martinelli reproductions: the closed form on the first frames of a martinelli-vi
run (with the filter's nominal identity calibration and zero biases, as in section VI) and its errors."""

from __future__ import annotations

import numpy as np

from previo.filter import attitude_error_deg, global_frame_state
from previo.init import closed_form


def closed_form_start(run, n_frames: int = 6):
    """(EkfState at T_in from the best admissible closed-form solution, scale, attitude error [deg],
    number of admissible solutions). Scale: |F^1 estimated| / |F^1 true| (distance to the first feature,
    which fixes the scale of the whole global-frame state); attitude: angle of R_true^T R_est."""
    res = closed_form(run.imu, run.frame_t_ns[:n_frames], run.bearings[:n_frames], None, run.params.gravity)
    sols = [s for s in res.solutions if s.positive_depths] or list(res.solutions)
    best = sols[0]
    x = global_frame_state(best.G, best.V, best.features)
    scale = np.linalg.norm(best.features[0]) / np.linalg.norm(run.features[0] - run.p[0])
    return x, scale, float(attitude_error_deg(x.R, run.R[0])), len(sols)
