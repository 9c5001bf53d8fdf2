"""`previo bench` finds bench/ from the current directory (or --dir), as after `pip install .` the package
has none beside it; arguments after `--` reach the benchmark script."""

from previo.cli import main

SCRIPT = "import sys\nprint('hello bench', sys.argv[1:])\n"


def checkout(tmp_path):
    (tmp_path / "bench").mkdir(parents=True)
    (tmp_path / "bench" / "bench_hello.py").write_text(SCRIPT)
    (tmp_path / "bench" / "bench_other.py").write_text("print('other')\n")
    (tmp_path / "python" / "deep").mkdir(parents=True)
    return tmp_path


def test_bench_runs_from_the_checkout_root_and_below(tmp_path, monkeypatch, capsys):
    root = checkout(tmp_path)
    for where in (root, root / "python" / "deep", root / "bench"):
        monkeypatch.chdir(where)
        assert main(["bench", "hello", "--", "--repeats", "3"]) == 0
        out = capsys.readouterr().out
        assert f"== {root / 'bench' / 'bench_hello.py'} --repeats 3" in out
        assert "hello bench ['--repeats', '3']" in out and "other" not in out


def test_bench_dir_option_and_clear_errors(tmp_path, monkeypatch, capsys):
    root = checkout(tmp_path / "co")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["bench", "hello"]) == 1
    err = capsys.readouterr().err
    assert "no bench/ folder with bench_*.py in" in err and "--dir" in err
    assert main(["bench", "hello", "--dir", str(root)]) == 0
    assert "hello bench []" in capsys.readouterr().out
    assert main(["bench", "nope", "--dir", str(root / "bench")]) == 1
    err = capsys.readouterr().err
    assert "no benchmark matches 'nope'" in err and "(there: hello, other)" in err
    assert main(["bench", "--dir", str(elsewhere)]) == 1
    assert f"--dir {elsewhere}: no bench_*.py there" in capsys.readouterr().err
