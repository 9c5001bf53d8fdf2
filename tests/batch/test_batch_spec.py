"""The batch spec and plan: grid expansion, task keys, and errors that name the spec and the entry."""

from __future__ import annotations

import pytest
from previo.batch import load_spec, plan, spec_from_args, spec_from_dict
from previo.batch.spec import parse_set


def test_grid_times_datasets_times_repeats(tmp_path):
    spec = spec_from_dict({"datasets": [{"scenario": "euroc-like", "seeds": "0-2", "duration": 4},
                                        {"path": "seq.csv", "groundtruth": "gt.csv", "window": [1, 3]}],
                           "grid": {"backend.window": [10, 20], "backend.loss": ["huber", "none"]},
                           "repeats": 2}, "s.yaml", str(tmp_path))
    tasks = plan(spec, str(tmp_path / "out"))
    assert len(tasks) == 4 * 2 * 2 * 2
    assert len({t["id"] for t in tasks}) == len({t["key"] for t in tasks}) == len(tasks)
    first = tasks[0]
    assert first["id"] == "euroc-like-d4-s0__backend.window=10+backend.loss=huber__r0"
    assert first["config"]["backend"]["window"] == 10 and first["config"]["backend"]["loss"] == "huber"
    assert first["data_path"] == str(tmp_path / "out" / "data" / "euroc-like-d4-s0")
    assert {t["group"] for t in tasks} == {"euroc-like-d4", "seq"}
    real = next(t for t in tasks if t["dataset"]["path"])
    assert real["dataset"]["groundtruth"] == str(tmp_path / "gt.csv") and real["dataset"]["window"] == (1.0, 3.0)


def test_key_follows_dataset_config_seed_and_version(tmp_path, monkeypatch):
    def keys(**grid):
        spec = spec_from_dict({"datasets": [{"scenario": "euroc-like", "seeds": [0, 1]}], "grid": grid}, "s")
        return [t["key"] for t in plan(spec, str(tmp_path))]

    a = keys(**{"backend.window": [10]})
    assert a == keys(**{"backend.window": [10]})  # stable: a rerun finds its tasks
    assert a[0] != a[1]  # the seed
    assert keys(**{"backend.window": [10]}) != keys(**{"backend.window": [11]})
    assert keys() == keys(**{"backend.window": [20]})  # the resolved config, not how it was written
    import previo

    monkeypatch.setattr(previo, "__version__", "9.9.9")
    assert keys(**{"backend.window": [10]}) != a


def test_short_form_reads_values_as_yaml(tmp_path):
    assert parse_set("backend.window=10,20") == ("backend.window", [10, 20])
    assert parse_set("backend.pixel_sigma=0.5,1") == ("backend.pixel_sigma", [0.5, 1])
    assert parse_set("init.in_motion=true,false") == ("init.in_motion", [True, False])
    spec = spec_from_args(["sim:figure-eight", str(tmp_path), str(tmp_path / "V1_01" / "mav0")],
                          ["backend.loss=huber,cauchy"], None, 1, "3,5", 4.0)
    assert [d.label for d in spec.datasets] == ["figure-eight-d4-s3", "figure-eight-d4-s5", tmp_path.name, "V1_01"]
    assert spec.grid == {"backend.loss": ["huber", "cauchy"]}
    with pytest.raises(ValueError, match="expected KEY=V1,V2"):
        parse_set("backend.window")
    with pytest.raises(ValueError, match="--seeds and --duration are for simulated datasets"):
        spec_from_args([str(tmp_path)], [], None, 1, "0-3", None)


@pytest.mark.parametrize("text, message", [
    ("datasets: []\n", "datasets must be a non-empty list"),
    ("datasets: [{scenario: nope}]\n", "datasets[0]: unknown scenario 'nope'"),
    ("datasets: [{scenario: euroc-like, seeds: 3}]\n", "datasets[0]: seeds must be a list of integers or a range"),
    ("datasets: [{path: a, seeds: [1]}]\n", "datasets[0]: unknown key(s) ['seeds']"),
    ("datasets: [{path: x/a}, {path: y/a}]\n", "datasets ['a'] appear twice"),
    ("datasets: [a]\ngrid: {backend.windw: [1]}\n", "unknown key(s) ['windw'] in section 'backend'"),
    ("datasets: [a]\ngrid: {window: [1]}\n", "grid key 'window' is not section.key"),
    ("datasets: [a]\ngrid: {backend.window: [10, 0]}\n", "backend.window must be in [2, 1000]"),
    ("datasets: [a]\nrepeats: 0\n", "repeats must be a positive integer"),
    ("datasets: [{path: a, window: [3, 1]}]\n", "window must be [start, end]"),
    ("datasets: [a]\neval: {align: sim4}\n", "eval.align must be one of"),
    ("datasets: [a]\nsweep: 1\n", "unknown key(s) ['sweep']"),
    ("datasets: [{path: null}]\n", "datasets[0]: path must be a path, got None"),
    ("datasets: [a\n", "invalid YAML"),
])
def test_bad_spec_names_file_and_entry(tmp_path, text, message):
    p = tmp_path / "spec.yaml"
    p.write_text(text)
    with pytest.raises(ValueError) as e:
        load_spec(p)
    assert message in str(e.value) and str(p) in str(e.value)


def test_the_documented_spec_is_valid(tmp_path):
    """The example spec of docs/batch.md parses (its config file written beside it)."""
    import pathlib
    import re

    doc = (pathlib.Path(__file__).parents[2] / "docs" / "batch.md").read_text()
    text = re.search(r"```yaml\n(datasets:.*?)```", doc, flags=re.DOTALL)[1]
    (tmp_path / "spec.yaml").write_text(text)
    (tmp_path / "base.yaml").write_text("backend:\n  max_iterations: 6\n")
    tasks = plan(load_spec(tmp_path / "spec.yaml"), str(tmp_path / "out"))
    assert len(tasks) == (1 + 50) * 3 * 2
    assert tasks[0]["dataset"]["window"] == (5.6, 30.0) and tasks[0]["config"]["backend"]["max_iterations"] == 6
