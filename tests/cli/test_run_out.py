"""`previo run --out DIR` is checked before any work: a file or a foreign non-empty directory is refused
with one line naming it, a previous run directory is replaced whole (docs/pipeline.md, "Run directory")."""

import json

import pytest

from previo.cli import main


def test_out_naming_a_file_is_refused_before_the_dataset_is_read(tmp_path, capsys):
    f = tmp_path / "notes.txt"
    f.write_text("mine")
    assert main(["run", str(tmp_path / "no-such-dataset"), "--out", str(f), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("previo run: error: --out ") and "is a file, not a directory" in err
    assert "Traceback" not in err and f.read_text() == "mine"


def test_out_in_a_non_run_directory_is_refused_and_left_alone(tmp_path, sim_dataset, capsys):
    d = tmp_path / "mine"
    d.mkdir()
    (d / "thesis.tex").write_text("x")
    assert main(["run", sim_dataset, "--out", str(d), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "is not empty and is not a previo run directory (it holds thesis.tex)" in err
    assert sorted(p.name for p in d.iterdir()) == ["thesis.tex"]


def test_out_under_a_file_is_refused(tmp_path, sim_dataset, capsys):
    (tmp_path / "f").write_text("x")
    assert main(["run", sim_dataset, "--out", str(tmp_path / "f" / "run"), "--quiet"]) == 1
    assert "cannot create the directory" in capsys.readouterr().err


@pytest.mark.slow
def test_a_previous_run_is_replaced_whole(tmp_path, sim_dataset, capsys):
    out = tmp_path / "run"
    assert main(["run", sim_dataset, "--out", str(out), "--quiet"]) == 0
    assert main(["report", str(out)]) == 0
    assert (out / "report.html").exists() and (out / "trajectory.png").exists()
    stamp = (out / "run.json").stat().st_mtime_ns
    capsys.readouterr()
    assert main(["run", sim_dataset, "--out", str(out)]) == 0
    assert f"replacing the previous run in {out}" in capsys.readouterr().out
    names = {p.name for p in out.iterdir()}
    assert "report.html" not in names and "trajectory.png" not in names  # nothing of the old run is left
    assert {"run.json", "trajectory.txt", "log.txt"} <= names
    assert (out / "run.json").stat().st_mtime_ns > stamp and json.loads((out / "run.json").read_text())["status"] == "complete"


def test_a_bad_dataset_leaves_the_previous_run_in_place(tmp_path, sim_dataset):
    out = tmp_path / "run"
    assert main(["run", sim_dataset, "--out", str(out), "--quiet"]) == 0
    before = sorted(p.name for p in out.iterdir())
    assert main(["run", str(tmp_path / "typo"), "--out", str(out), "--quiet"]) == 1
    assert sorted(p.name for p in out.iterdir()) == before
