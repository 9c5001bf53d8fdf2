"""`previo eval`'s RPE applies --window and says what --align does to it (only sim3's scale changes relative
errors), with labelled columns; OpenVINS's published V1_01 trajectory as the estimate."""

import json

import pytest
from previo.cli import main

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml


@pytest.fixture()
def files(shared_data):
    return [str(shared_data / "peers" / "openvins_V1_01_easy.txt"), str(shared_data / "groundtruth" / "V1_01_easy.csv")]


def rpe_table(out):
    lines = out.split("\n")
    k = next(i for i, ln in enumerate(lines) if ln.split()[:2] == ["d", "[m]"])
    return [ln for ln in lines[k + 1:] if ln.strip()]


def test_rpe_applies_the_window(files, capsys):
    assert main(["eval", *files]) == 0
    whole = capsys.readouterr().out
    assert main(["eval", *files, "--window", "5.6", "30"]) == 0
    windowed = capsys.readouterr().out
    assert "RPE over 5.6-30 s" in windowed and "ground-truth path length between the two poses" in windowed
    assert rpe_table(whole) != rpe_table(windowed)
    # the windowed path is ~8 m long: its longest segment is half of it, not the whole run's 29 m
    assert float(rpe_table(whole)[-1].split()[0]) == pytest.approx(29.12, abs=0.01)
    assert float(rpe_table(windowed)[-1].split()[0]) < 5.0


def test_rpe_and_align(files, capsys, tmp_path):
    tables = {}
    for align in ("se3", "posyaw", "sim3"):
        assert main(["eval", *files, "--align", align, "--json", str(tmp_path / f"{align}.json")]) == 0
        out = capsys.readouterr().out
        tables[align] = rpe_table(out)
        if align == "sim3":
            assert "RPE (after the sim3 scale)" in out
        else:
            assert f"--align {align} does not change it" in out
    assert tables["se3"] == tables["posyaw"]
    assert tables["sim3"] != tables["se3"]  # OpenVINS's scale is off by 0.4 %
    header = "   d [m]  pairs  mean [m] median [m]  rmse [m] mean/d [%]"
    assert main(["eval", *files]) == 0 and header in capsys.readouterr().out
    rpe = json.loads((tmp_path / "sim3.json").read_text())["rpe"]
    assert rpe["align"] == "sim3" and rpe["window"] is None and len(rpe["segments"]) == 6
