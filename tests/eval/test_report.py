import json

import numpy as np

from previo.cli import main
from previo.datasets import Trajectory, write_euroc_groundtruth, write_tum


def fake_run(tmp_path, with_gt=True):
    n = 200
    t = 1_000_000_000 + np.arange(n) * 50_000_000
    a = np.linspace(0, 2 * np.pi, n)
    p = np.c_[np.cos(a), np.sin(a), np.zeros(n)]
    q = np.tile([1.0, 0, 0, 0], (n, 1))
    bias = np.tile([0.01, -0.02, 0.03], (n, 1))
    gt = Trajectory(t, p, q, np.zeros((n, 3)), bias, bias)
    est = Trajectory(t, p + 0.01, q, np.zeros((n, 3)), bias * 1.1, bias * 0.9)
    run = tmp_path / "run"
    run.mkdir()
    write_tum(run / "trajectory.txt", est)
    wobble = 0.02 * np.c_[np.sin(7 * a), np.zeros(n), np.zeros(n)]  # the online estimate: worse
    write_tum(run / "trajectory_causal.txt", Trajectory(t, p + 0.01 + wobble, q, np.zeros((n, 3)), bias, bias))
    write_euroc_groundtruth(run / "states.csv", est)
    np.savetxt(run / "timing.csv", np.c_[t, np.full(n, 2.0), np.full(n, 1.0)], delimiter=",",
               header="t_ns,frontend_ms,backend_ms", comments="", fmt=["%d", "%.3f", "%.3f"])
    info = {"dataset": "fake"}
    if with_gt:
        write_euroc_groundtruth(tmp_path / "gt.csv", gt)
        info["groundtruth"] = str(tmp_path / "gt.csv")
    (run / "run.json").write_text(json.dumps(info))
    return run


def test_report_is_self_contained_html_with_plots(tmp_path, capsys):
    run = fake_run(tmp_path)
    assert main(["report", str(run)]) == 0
    page = (run / "report.html").read_text()
    # Online and final side by side; a constant offset is removed by the SE(3) alignment.
    from previo.eval import ate, load_trajectory

    online = ate(load_trajectory(run / "trajectory_causal.txt"), load_trajectory(tmp_path / "gt.csv"))
    assert online.rmse > 0.01
    assert f"<th>online (trajectory_causal.txt): the estimate of each frame when it was made</th><td>{online.rmse * 100:.2f}</td>" in page
    assert "<th>final (trajectory.txt): after the smoother is done with it</th><td>0.00</td>" in page
    assert page.count("data:image/png;base64,") == 4
    for name in ("trajectory.png", "error.png", "timing.png", "biases.png"):
        assert (run / name).stat().st_size > 5000
    assert "report.html" in capsys.readouterr().out


def test_report_without_groundtruth_and_bad_dir(tmp_path, capsys):
    run = fake_run(tmp_path, with_gt=False)
    assert main(["report", str(run)]) == 0
    assert "no ground truth" in (run / "report.html").read_text()
    assert main(["report", str(tmp_path / "nope")]) == 1
    assert "a `previo run` output directory?" in capsys.readouterr().err
