"""`previo report` for a person: the ground truth cropped to the estimate's span (with a margin) and drawn so
that it shows under the estimate, a run table without raw JSON or nanosecond stamps, and a timing panel
that says what was timed for a feature-track run (the back-end on keyframes, not a single spike)."""

import json
import re

import cv2
import numpy as np
import pytest
from previo.cli import main
from previo.datasets import Trajectory, write_euroc_groundtruth, write_tum
from previo.eval.report import _timing_stages, crop_reference

S = 1_000_000_000


def circle(t_s):
    t = np.asarray(t_s, float)
    n = len(t)
    p = np.c_[np.cos(0.3 * t), np.sin(0.3 * t), 0.1 * t]
    b = np.tile([0.01, -0.02, 0.03], (n, 1))
    return Trajectory((t * S).astype(np.int64) + 7 * S, p, np.tile([1.0, 0, 0, 0], (n, 1)), np.zeros((n, 3)), b, b)


def test_reference_cropped_to_the_estimate_with_a_margin():
    ref = circle(np.arange(0, 145, 0.005))
    est = circle(np.arange(40, 70, 0.05))
    c = crop_reference(ref, est)
    assert (c.t_ns[0] - 7 * S) / S == pytest.approx(37.0, abs=0.01)  # 10 % of the 30 s span on each side
    assert (c.t_ns[-1] - 7 * S) / S == pytest.approx(72.945, abs=0.01)  # the span ends at 69.95 s
    short = circle(np.arange(40, 45, 0.05))  # a 5 s estimate: the margin is at least 1 s
    assert (crop_reference(ref, short).t_ns[0] - 7 * S) / S == pytest.approx(39.0, abs=0.01)


@pytest.fixture(scope="module")
def track_run(sim_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "run"
    assert main(["run", sim_dataset, "--out", str(out), "--quiet"]) == 0
    assert main(["report", str(out)]) == 0
    return out


@pytest.mark.slow
def test_run_table_is_for_a_person(track_run):
    page = (track_run / "report.html").read_text()
    table = page.split("<h2>Run</h2>")[1].split("<h2>Plots</h2>")[0]
    text = re.sub(r"<[^>]+>", " ", table)
    assert "{" not in text and "[{" not in text  # no raw JSON
    assert not re.search(r"\d{12,}", text)  # no nanosecond stamps
    assert not re.search(r"\.\d{6,}", text)  # rounded floats
    assert "121 posed of 121 processed" in text and "1: standstill at t = 0.00 s, 21 keyframes" in text
    assert "t = 0.00 s: initialized: standstill" in text and "6 s of data in" in text


def test_timing_of_a_track_run_shows_the_keyframe_back_end(track_run):
    from previo.eval import report

    timing = np.atleast_1d(np.genfromtxt(track_run / "timing.csv", delimiter=",", names=True))
    t_ns = np.loadtxt(track_run / "timing.csv", delimiter=",", skiprows=1, usecols=0, dtype=np.int64)
    stages = _timing_stages(timing, report._keyframes(track_run, t_ns))
    assert [(s[0], s[2].size) for s in stages] == [("back-end, keyframes", 21), ("back-end, other frames", 100),
                                                   ("whole frame", 121)]
    kf, other = stages[0][2], stages[1][2]
    # The smoother's cost is on keyframes, the other frames' refinement is small: both are shown.
    assert np.median(kf) > 3 * np.median(other)
    assert (track_run / "timing.png").stat().st_size > 20_000


def test_ground_truth_shows_under_an_estimate_on_top_of_it(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    gt = circle(np.arange(0, 20, 0.05))
    write_tum(run / "trajectory.txt", gt)  # an estimate exactly on the ground truth
    write_euroc_groundtruth(tmp_path / "gt.csv", gt)
    (run / "run.json").write_text(json.dumps({"groundtruth": str(tmp_path / "gt.csv")}))
    assert main(["report", str(run)]) == 0
    img = cv2.imread(str(run / "trajectory.png"))
    grey = np.all(np.abs(img.astype(int) - 179) <= 3, axis=2).sum()  # the ground truth's 0.7 grey
    blue = np.all(np.abs(img.astype(int) - [180, 119, 31]) <= 10, axis=2).sum()  # matplotlib's C0 (BGR)
    assert grey > 2000 and blue > 1000  # both lines visible although they coincide
