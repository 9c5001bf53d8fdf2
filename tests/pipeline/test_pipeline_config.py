"""PipelineConfig: documented defaults, YAML sections, and errors that name the file and the key."""

from __future__ import annotations

import pytest
from previo.pipeline import PipelineConfig, load_config
from previo.pipeline.config import write_config


def test_defaults_match_the_documented_table():
    c = PipelineConfig()
    assert (c.backend.window, c.backend.pixel_sigma, c.backend.model, c.backend.loss) == (15, 1.0, "structureless", "cauchy")
    assert (c.tracking.min_features, c.tracking.max_imu_only_s, c.tracking.max_imu_gap_s) == (8, 1.0, 0.05)
    assert (c.init.standstill_acc_dev, c.init.standstill_gyro_dev, c.init.in_motion_min_frames) == (0.15, 0.01, 10)
    assert (c.input.source, c.input.keyframe_every) == ("auto", 4)
    assert c.frontend.max_features == 150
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
    ("tracking:\n  max_imu_only_s: -1\n", "tracking.max_imu_only_s must be > 0"),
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
