"""`previo demo` says where it writes and keeps only what the report needs: the rendered images are deleted
after the run unless --keep-images, which keeps them for the next identical demo (docs/pipeline.md)."""

import json

import pytest

from previo.cli import main


def _mb(path):
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6


@pytest.mark.slow
def test_demo_keeps_only_the_report_unless_asked(tmp_path, capsys):
    out = tmp_path / "demo"
    args = ["demo", "--duration", "4.5", "--out", str(out), "--quiet"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert f"demo: writing to {out}" in text and "deleted the rendered sequence" in text
    assert f"report: {out / 'run' / 'report.html'}" in text and "ATE (se3" in text
    assert (out / "run" / "report.html").stat().st_size > 10_000
    assert sorted(p.name for p in out.iterdir()) == ["demo.json", "groundtruth.csv", "run"]
    assert _mb(out) < 3.0
    # the report can be regenerated later: run.json names the kept ground truth
    assert json.loads((out / "run" / "run.json").read_text())["groundtruth"] == str(out / "groundtruth.csv")
    assert main(["report", str(out / "run")]) == 0

    assert main(args + ["--keep-images"]) == 0
    assert "kept for the next demo" in capsys.readouterr().out
    images = list((out / "standstill-start-seed0" / "mav0" / "cam0" / "data").glob("*.png"))
    assert len(images) == 91  # 4.5 s at 20 Hz
    assert main(args) == 0
    assert "reusing the rendered sequence kept in" in capsys.readouterr().out
    assert (out / "standstill-start-seed0").is_dir()  # kept images stay kept


def test_demo_refuses_a_foreign_directory(tmp_path, capsys):
    (tmp_path / "x.txt").write_text("x")
    assert main(["demo", "--out", str(tmp_path), "--quiet"]) == 1
    assert "is not a previo demo directory" in capsys.readouterr().err
