"""`previo reproduce martinelli-ekf` shows a progress bar on a terminal and uses enough trajectories (20 by
default) for its "fraction diverged" to come in steps of 0.05."""

import sys

from previo.cli import main


def test_martinelli_ekf_progress_and_fraction(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main(["reproduce", "martinelli-ekf", "--trials", "2", "--duration", "1", "--out", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert "martinelli-ekf" in captured.err and "2/2" in captured.err and "trajectory" in captured.err
    assert "2 trajectories of 1 s" in captured.out and "(0.00)" in captured.out  # two decimals: 1/20 shows
    assert main(["reproduce", "martinelli-ekf", "--trials", "0", "--out", str(tmp_path)]) == 1
    assert "--trials and --jobs must be at least 1" in capsys.readouterr().err


def test_martinelli_ekf_default_trials(capsys):
    try:
        main(["reproduce", "martinelli-ekf", "--help"])
    except SystemExit:
        pass
    out = " ".join(capsys.readouterr().out.split())
    assert "random trajectories (default: 20)" in out and "--jobs" in out
