"""Pipeline settings (`PipelineConfig`) with their defaults and the YAML loader; every key is documented in
docs/pipeline.md. A YAML config has one optional section per part:

    frontend: {max_features: 150, ...}   # previo.frontend.FrontendConfig
    backend:  {window: 20, ...}          # BackendConfig
    init:     {standstill_acc_dev: 0.15, ...}  # InitConfig
    tracking: {min_features: 8, ...}     # TrackingConfig
    input:    {source: auto, ...}        # InputConfig

Unknown sections or keys and values of the wrong type are errors naming the file and the key.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import yaml

from previo.datasets.errors import short_repr
from previo.frontend.config import FrontendConfig


@dataclass
class InputConfig:
    # "auto": images through the front-end when the dataset has them, else its feature tracks;
    # "images" or "tracks" force one.
    source: str = "auto"
    # Track files and datasets whose tracks are used directly: every k-th frame is a keyframe (0.3 s at
    # 20 Hz; docs/pipeline.md has the sweep on V1_01 and the simulated scenarios).
    keyframe_every: int = 6
    # Process only frames in [start_s, end_s] seconds after the first frame (end_s 0: to the end).
    start_s: float = 0.0
    end_s: float = 0.0
    # Decode the next image in a worker thread while the current one is tracked (a second core).
    prefetch: bool = True


@dataclass
class BackendConfig:
    # The smoother (docs/pipeline.md, "Smoother"): "fixed-lag" (the window below) or "full" (incremental
    # smoothing over the whole run, docs/incremental_smoothing.md), which continues in a new smoother
    # after full_max_keyframes keyframes (its memory bound).
    smoother: str = "fixed-lag"
    full_max_keyframes: int = 1000
    # Fixed-lag smoother (previo.backend): keyframes in the window, pixel noise, landmark model, robust loss.
    window: int = 20
    pixel_sigma: float = 0.5
    model: str = "structureless"
    loss: str = "cauchy"
    loss_threshold: float = 3.0
    max_iterations: int = 8
    min_parallax_deg: float = 1.0
    max_speed: float = 30.0


@dataclass
class InitConfig:
    # Standstill test on the IMU (previo.init.detect_standstill): consecutive windows of
    # `standstill_window_s` whose mean accelerometer and gyro stay within these deviations of the first
    # window's means (window means, because a standing MAV's rotors vibrate: |acc| std 0.12-0.34 m/s^2 in
    # V1_01's first 3.5 s).
    standstill_window_s: float = 0.5
    standstill_acc_dev: float = 0.15
    standstill_gyro_dev: float = 0.01
    # Closed-form in-motion initializer (previo.init.initialize_in_motion) when the start is not still.
    in_motion: bool = True
    # With 1 px noise the closed form over 4 frames (0.15 s) gets the velocity wrong by ~0.7 m/s on the
    # euroc-like scenario and the smoother diverges; 10 frames (0.45 s) start it within its reach.
    in_motion_min_frames: int = 10
    in_motion_max_frames: int = 20
    # After an in-motion start nothing is marginalized before the window spans this long [s]: tilt and
    # accelerometer bias separate only as the vehicle turns (FixedLagOptions.initial_span_s,
    # docs/martinelli.md section 9).
    in_motion_span_s: float = 7.0
    # Prior of the first keyframe (standard deviations).
    sigma_yaw: float = 1e-3
    sigma_pos: float = 1e-3
    sigma_vel: float = 0.01
    # In-motion start: the prior of the visual-inertial MAP over the closed form's window
    # (previo.init.refine_window), loose in tilt and velocity; the smoother starts from that MAP with the
    # same prior and replays the window (docs/martinelli.md section 9).
    sigma_tilt_in_motion: float = 0.1
    sigma_vel_in_motion: float = 1.0
    sigma_acc_bias: float = 0.1
    sigma_gyro_bias: float = 0.01


@dataclass
class TrackingConfig:
    # A keyframe with fewer observations than `min_features` is "lost": the state is propagated with the
    # IMU only; after `max_imu_only_s` of loss (or an IMU gap longer than `max_imu_gap_s`; shorter dropouts
    # are bridged by interpolation, pipeline/imu_screen.py) the smoother is
    # re-initialized at the next usable keyframe.
    min_features: int = 8
    max_imu_only_s: float = 1.0
    max_imu_gap_s: float = 0.1
    # Prior of a re-initialization (standard deviations; rotation in rad, position in m).
    reinit_sigma_rot: float = 0.05
    reinit_sigma_pos: float = 0.5
    reinit_sigma_vel: float = 1.0
    # Standstill anywhere in the run (docs/pipeline.md, "Standstill and motion onset"): a keyframe whose
    # IMU interval looks at rest (init.standstill_acc_dev / standstill_gyro_dev on the interval's means,
    # against the estimate's gravity and biases) and whose tracks moved less than `still_disparity_px`
    # (median, against the first keyframe of the still stretch) gets a zero-velocity factor
    # (`zero_velocity_sigma` m/s). When motion is detected, the factors of the keyframes of the last
    # `onset_lookback_s` are taken off again: a smooth start is detected late.
    zero_velocity: bool = True
    still_disparity_px: float = 3.0
    zero_velocity_sigma: float = 0.01
    onset_lookback_s: float = 0.6


_SECTIONS = {"input": InputConfig, "backend": BackendConfig, "init": InitConfig, "tracking": TrackingConfig}
_CHOICES = {("input", "source"): ("auto", "images", "tracks"), ("backend", "model"): ("structureless", "landmark"),
            ("backend", "smoother"): ("fixed-lag", "full"),
            ("backend", "loss"): ("cauchy", "huber", "none")}


# Accepted ranges (inclusive; every number must also be finite). A value outside makes no sense or makes
# the run hang or allocate without bound (docs/pipeline.md, Configuration); keys not listed must be > 0.
_RANGES = {
    ("input", "keyframe_every"): (1, 1000), ("input", "start_s"): (0.0, 1e7), ("input", "end_s"): (0.0, 1e7),
    ("backend", "window"): (2, 1000), ("backend", "full_max_keyframes"): (10, 10_000_000), ("backend", "pixel_sigma"): (1e-3, 100.0),
    ("backend", "loss_threshold"): (1e-3, 1e3), ("backend", "max_iterations"): (1, 1000),
    ("backend", "min_parallax_deg"): (0.0, 90.0), ("backend", "max_speed"): (1e-3, 1e4),
    ("init", "standstill_window_s"): (1e-3, 60.0), ("init", "in_motion_min_frames"): (3, 1000),
    ("init", "in_motion_max_frames"): (3, 1000), ("init", "in_motion_span_s"): (0.0, 3600.0),
    ("tracking", "min_features"): (1, 100_000), ("tracking", "max_imu_only_s"): (1e-3, 3600.0),
    ("tracking", "max_imu_gap_s"): (1e-3, 3600.0),
}
_SIGMA_MAX = 1e6  # prior standard deviations and standstill deviations: (0, 1e6]


@dataclass
class PipelineConfig:
    frontend: FrontendConfig = field(default_factory=FrontendConfig)
    input: InputConfig = field(default_factory=InputConfig)
    backend: BackendConfig = field(default_factory=BackendConfig)
    init: InitConfig = field(default_factory=InitConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)

    def __post_init__(self):
        for name in _SECTIONS:
            _check_section(name, getattr(self, name), "pipeline config")

    def to_dict(self) -> dict:
        return {"frontend": self.frontend.to_dict(), **{n: asdict(getattr(self, n)) for n in _SECTIONS}}

    @classmethod
    def from_dict(cls, d: dict | None, source: str = "pipeline config") -> PipelineConfig:
        d = d or {}
        if not isinstance(d, dict):
            raise ValueError(f"{source}: expected a mapping of sections, got {type(d).__name__}")  # noqa: TRY004 - a user-facing config error
        known = ["frontend", *_SECTIONS]
        unknown = sorted(set(d) - set(known))
        if unknown:
            raise ValueError(f"{source}: unknown section(s) {unknown}; known: {known}")
        parts: dict[str, Any] = {}
        for name, value in d.items():
            if value is None:
                continue
            if not isinstance(value, dict):
                raise ValueError(f"{source}: section '{name}' must be a mapping, got {short_repr(value)}")  # noqa: TRY004
            if name == "frontend":
                parts[name] = FrontendConfig.from_dict(value, f"{source}: frontend")
            else:
                parts[name] = _section(name, value, source)
        return cls(**parts)


def _section(name: str, values: dict, source: str):
    klass = _SECTIONS[name]
    defaults = klass()
    known = {f.name for f in fields(klass)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {unknown} in section '{name}'; known: {sorted(known)}")
    for key, v in values.items():
        want = type(getattr(defaults, key))
        ok = isinstance(v, want) and not (want is not bool and isinstance(v, bool))
        if want is float and isinstance(v, (int, str)) and not isinstance(v, bool):
            try:  # an int, or YAML 1.1's string for an exponent without a dot ("1e-3")
                v = float(v)
                values = {**values, key: v}
                ok = True
            except ValueError:
                pass
        if not ok:
            raise ValueError(f"{source}: {name}.{key} must be of type {want.__name__}, got {short_repr(v)}")
    sec = klass(**values)
    _check_section(name, sec, source)
    return sec


def _check_section(name: str, sec, source: str) -> None:
    for f in fields(sec):
        v = getattr(sec, f.name)
        key = f"{source}: {name}.{f.name}"
        if (name, f.name) in _CHOICES:
            if v not in _CHOICES[(name, f.name)]:
                raise ValueError(f"{key} must be one of {list(_CHOICES[(name, f.name)])}, got {short_repr(v)}")
        elif isinstance(v, bool):
            continue
        elif isinstance(v, (int, float)):
            lo, hi = _RANGES.get((name, f.name), (0.0, _SIGMA_MAX))
            ok = lo <= v <= hi if (name, f.name) in _RANGES else lo < v <= hi
            if not ok:
                bounds = f"in [{lo:g}, {hi:g}]" if (name, f.name) in _RANGES else f"in (0, {hi:g}]"
                raise ValueError(f"{key} must be {bounds}, got {short_repr(v)}")
    if name == "init" and sec.in_motion_min_frames > sec.in_motion_max_frames:
        raise ValueError(f"{source}: init.in_motion_min_frames ({sec.in_motion_min_frames}) exceeds "
                         f"in_motion_max_frames ({sec.in_motion_max_frames})")


def read_yaml_file(path, what: str = "config file"):
    """The YAML document of a file; every failure is one error naming the file (and the line of a YAML
    syntax error). `what` names the file's role in the messages."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            return yaml.safe_load(f)
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} {path} not found") from None
    except IsADirectoryError:
        raise ValueError(f"{what} {path} is a directory, not a YAML file") from None
    except (UnicodeDecodeError, PermissionError) as e:
        raise ValueError(f"{what} {path} cannot be read as text: {type(e).__name__}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ValueError(f"{path}{where}: invalid YAML: {getattr(e, 'problem', e)}") from None


def load_config(path=None) -> PipelineConfig:
    """The defaults, overridden by a YAML file's sections when a path is given."""
    if path is None:
        return PipelineConfig()
    return PipelineConfig.from_dict(read_yaml_file(path), os.fspath(path))


def write_config(path, config: PipelineConfig) -> None:
    with open(path, "w", encoding="utf-8") as f:
        yaml.safe_dump(config.to_dict(), f, sort_keys=False)
