"""The Martinelli reproduction commands run end to end (small sizes here; the full runs are
`previo reproduce martinelli-init` (500 runs), `martinelli-ekf`, `martinelli-table1`)."""

import pathlib

from previo.cli import main


def test_table1_reproduction_agrees_with_the_paper(tmp_path, capsys):
    assert main(["reproduce", "martinelli-table1", "--out", str(tmp_path)]) == 0
    assert "29/29 cases agree with Table I" in capsys.readouterr().out
    assert (pathlib.Path(tmp_path) / "martinelli_table1.png").stat().st_size > 1000


def test_init_and_ekf_reproductions_write_tables_and_plots(tmp_path, capsys):
    assert main(["reproduce", "martinelli-init", "--runs", "5", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "martinelli_init.png").exists() and (tmp_path / "martinelli_init.csv").exists()
    assert main(["reproduce", "martinelli-ekf", "--trials", "1", "--duration", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "scale error [%]" in out and "closed-form start" in out
    assert (tmp_path / "martinelli_ekf.png").exists()
