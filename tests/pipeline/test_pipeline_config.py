"""PipelineConfig: documented defaults, YAML sections, and errors that name the file and the key."""

from __future__ import annotations

import pytest
from previo.pipeline import PipelineConfig, load_config
from previo.pipeline.config import write_config


def test_defaults_match_the_documented_table():
    """Every single-key row `| section.key | value | ...` of docs/pipeline.md's defaults table states the
    dataclass default."""
    import dataclasses
    import pathlib
    import re

    c = PipelineConfig()
    doc = (pathlib.Path(__file__).parents[2] / "docs" / "pipeline.md").read_text()
    rows = re.findall(r"^\| (\w+)\.(\w+) \| ([^|]+?) \|", doc, flags=re.M)
    checked = 0
    for section, key, value in rows:
        if section == "frontend" or not hasattr(c, section):
            continue
        actual = getattr(getattr(c, section), key)
        expected = {"true": True, "false": False}.get(value, value)
        if isinstance(actual, (int, float)) and not isinstance(actual, bool):
            expected = type(actual)(float(expected))
        assert actual == expected, f"{section}.{key}: default {actual!r}, docs/pipeline.md says {value!r}"
        checked += 1
    assert checked >= 10, rows
    assert all(dataclasses.is_dataclass(getattr(c, s)) for s in ("backend", "tracking", "init", "input"))
    assert load_config(None) == c


def test_yaml_sections_override_and_round_trip(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("backend:\n  window: 7\n  loss: huber\ntracking:\n  max_imu_only_s: 2\nfrontend:\n  max_features: 90\n")
    c = load_config(p)
    assert c.backend.window == 7 and c.backend.loss == "huber" and c.frontend.max_features == 90
    assert c.tracking.max_imu_only_s == 2.0 and isinstance(c.tracking.max_imu_only_s, float)
    assert c.init == PipelineConfig().init
    out = tmp_path / "out.yaml"
    write_config(out, c)
    assert load_config(out) == c


@pytest.mark.parametrize("text, message", [
    ("backend:\n  windw: 7\n", "unknown key(s) ['windw'] in section 'backend'"),
    ("solver:\n  x: 1\n", "unknown section(s) ['solver']"),
    ("backend:\n  window: 7.5\n", "backend.window must be of type int"),
    ("backend:\n  loss: l2\n", "backend.loss must be one of"),
    ("tracking:\n  max_imu_only_s: -1\n", "tracking.max_imu_only_s must be in [0.001, 3600], got -1.0"),
    # impossible or unbounded values (each made a run "complete" with metres of error or hang)
    ("backend:\n  pixel_sigma: .inf\n", "backend.pixel_sigma must be in [0.001, 100], got inf"),
    ("backend:\n  pixel_sigma: 1e-300\n", "backend.pixel_sigma must be in [0.001, 100]"),
    ("backend:\n  loss_threshold: .inf\n", "backend.loss_threshold must be in [0.001, 1000]"),
    ("backend:\n  window: 1\n", "backend.window must be in [2, 1000], got 1"),
    ("input:\n  keyframe_every: 1000000000\n", "input.keyframe_every must be in [1, 1000]"),
    ("tracking:\n  max_imu_gap_s: 1.0e-9\n", "tracking.max_imu_gap_s must be in [0.001, 3600]"),
    ("init:\n  sigma_pos: .nan\n", "init.sigma_pos must be in (0, 1e+06], got nan"),
    ("frontend:\n  grid_cols: 10000\n", "FrontendConfig.grid_cols must be an integer in [1, 100], got 10000"),
    ("init:\n  in_motion: 1\n", "init.in_motion must be of type bool"),
    ("init:\n  in_motion_min_frames: 30\n", "in_motion_min_frames (30) exceeds"),
    ("frontend:\n  max_featurs: 3\n", "unknown front-end setting"),
    ("backend: 3\n", "section 'backend' must be a mapping"),
    ("backend:\n  window: [1\n", "invalid YAML"),
])
def test_bad_config_names_file_and_key(tmp_path, text, message):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ValueError) as e:
        load_config(p)
    assert message in str(e.value) and str(p) in str(e.value)


def test_missing_config_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        load_config(tmp_path / "nope.yaml")


@pytest.mark.parametrize("key", ["backend:\n  pixel_sigma", "frontend:\n  max_features"])
def test_yaml_alias_bomb_in_a_setting_is_cheap(tmp_path, key):
    """9^30 list elements by reference: the message prints a bounded prefix (was minutes and GBs)."""
    import time

    levels = ["&a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]  # anchors inside the value: no unknown key is met first
    levels += [f"&a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]" for k in range(1, 30)]
    p = tmp_path / "bomb.yaml"
    p.write_text(f"{key}: [" + ", ".join(levels) + "]\n")
    start = time.perf_counter()
    with pytest.raises(ValueError) as e:
        load_config(p)
    assert time.perf_counter() - start < 5.0  # generous on a loaded machine; measured ~10 ms
    assert len(str(e.value)) < 400 and str(p) in str(e.value)
