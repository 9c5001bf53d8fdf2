"""The batch spec (docs/batch.md): datasets (paths, simulated scenarios with seeds) x a grid of config
overrides x repeats, read from YAML or built from the short command line. Every mistake is an error naming
the spec and the entry, found before any task runs."""

from __future__ import annotations

import itertools
import os
import re
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import yaml

from previo.pipeline.config import PipelineConfig, load_config, read_yaml_file

_DATASET_KEYS = {"path", "name", "groundtruth", "imu_yaml", "calib", "window"}
_SIM_KEYS = {"scenario", "name", "seeds", "duration", "imu_noise", "camera_noise", "window"}
_SPEC_KEYS = {"datasets", "config", "grid", "repeats", "eval"}
_EVAL_KEYS = {"align", "max_diff"}


@dataclass(frozen=True)
class DatasetSpec:
    """One dataset: a path (EuRoC folder, bag, track file), or one seed of a simulated scenario, which the
    batch writes under DIR/data/<label> as `previo sim` does. window: ATE window [s] after the ground
    truth's first stamp, or None."""

    label: str
    path: str | None = None
    groundtruth: str | None = None
    imu_yaml: str | None = None
    calib: str | None = None
    scenario: str | None = None
    seed: int | None = None
    duration: float | None = None
    imu_noise: bool = True
    camera_noise: bool = True
    window: tuple[float, float] | None = None

    @property
    def group(self) -> str:
        """What the seeds of a scenario share: the box plots' dataset."""
        return self.label if self.scenario is None else self.label.rsplit("-s", 1)[0]

    def identity(self) -> dict:
        """What the task key holds of the dataset."""
        if self.scenario is None:
            return {"path": self.path, "groundtruth": self.groundtruth, "imu_yaml": self.imu_yaml, "calib": self.calib}
        return {"scenario": self.scenario, "seed": self.seed, "duration": self.duration, "imu_noise": self.imu_noise,
                "camera_noise": self.camera_noise}


@dataclass
class Spec:
    source: str  # the spec file, or "command line"
    datasets: list[DatasetSpec]
    base: dict  # the resolved base config (every key)
    grid: dict[str, list]  # "section.key" -> values
    repeats: int = 1
    eval: dict = field(default_factory=lambda: {"align": "se3", "max_diff": 0.01})

    def settings(self) -> list[tuple[dict, PipelineConfig]]:
        """(overrides, resolved config) per grid point, in grid order (the first key varies slowest)."""
        keys = list(self.grid)
        out = []
        for values in itertools.product(*(self.grid[k] for k in keys)):
            overrides = dict(zip(keys, values))
            out.append((overrides, resolve(self.base, overrides, self.source)))
        return out


def parse_seeds(value, where: str) -> list[int]:
    """A list of integers, or a string 'A-B' (inclusive) or 'A,B,C'."""
    if isinstance(value, list) and value and all(isinstance(s, int) and not isinstance(s, bool) for s in value):
        return value
    if isinstance(value, str):
        m = re.fullmatch(r"\s*(\d+)\s*-\s*(\d+)\s*", value)
        if m and int(m[1]) <= int(m[2]):
            return list(range(int(m[1]), int(m[2]) + 1))
        if re.fullmatch(r"\s*\d+(\s*,\s*\d+)*\s*", value):
            return [int(s) for s in value.split(",")]
    raise ValueError(f"{where}: seeds must be a list of integers or a range 'A-B', got {value!r}")


def resolve(base: dict, overrides: dict, source: str) -> PipelineConfig:
    """The base config with "section.key" overrides, validated (errors name the source and the key)."""
    d = {s: dict(v) for s, v in base.items()}
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        if section not in d or not name:
            raise ValueError(f"{source}: grid key '{key}' is not section.key with a section of {sorted(d)} "
                             "(docs/pipeline.md)")
        d[section][name] = value
    return PipelineConfig.from_dict(d, f"{source}: grid {overrides}")


def _label(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=+-]", "_", text)


def setting_label(overrides: dict) -> str:
    return "+".join(f"{k}={v}" for k, v in overrides.items()) or "defaults"


def _window(value, where):
    if value is None:
        return None
    if (isinstance(value, list) and len(value) == 2 and all(isinstance(v, (int, float)) for v in value)
            and 0 <= value[0] < value[1]):
        return (float(value[0]), float(value[1]))
    raise ValueError(f"{where}: window must be [start, end] seconds with 0 <= start < end, got {value!r}")


def _path(value, base_dir: str, where: str) -> str:
    if not isinstance(value, str):
        raise ValueError(f"{where} must be a path, got {value!r}")  # noqa: TRY004 - a user-facing spec error
    return os.path.abspath(os.path.join(base_dir, os.path.expanduser(value)))


def _optional_path(value, base_dir: str, where: str) -> str | None:
    return None if value is None else _path(value, base_dir, where)


def _dataset_entries(entry, where: str, base_dir: str) -> list[DatasetSpec]:
    from previo.sim import SCENARIOS

    if isinstance(entry, str):
        entry = {"path": entry}
    if not isinstance(entry, dict) or ("path" in entry) == ("scenario" in entry):
        raise ValueError(f"{where}: a dataset is a path or a mapping with 'path' or 'scenario', got {entry!r}")
    keys = _DATASET_KEYS if "path" in entry else _SIM_KEYS
    unknown = sorted(set(entry) - keys)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; known: {sorted(keys)}")
    window = _window(entry.get("window"), where)
    name = entry.get("name")
    if name is not None and not isinstance(name, str):
        raise ValueError(f"{where}: name must be a string, got {name!r}")
    if "path" in entry:
        path = _path(entry["path"], base_dir, f"{where}: path")
        stem = os.path.basename(path.rstrip("/"))
        if stem == "mav0":  # an EuRoC folder given by its mav0/: named after the sequence
            stem = os.path.basename(os.path.dirname(path.rstrip("/")))
        return [DatasetSpec(_label(name or stem.removesuffix(".csv")), path,
                            _optional_path(entry.get("groundtruth"), base_dir, f"{where}: groundtruth"),
                            _optional_path(entry.get("imu_yaml"), base_dir, f"{where}: imu_yaml"),
                            _optional_path(entry.get("calib"), base_dir, f"{where}: calib"), window=window)]
    scen = entry["scenario"]
    if scen not in SCENARIOS:
        raise ValueError(f"{where}: unknown scenario {scen!r}; known: {list(SCENARIOS)}")
    seeds = parse_seeds(entry.get("seeds", [0]), where)
    duration = entry.get("duration")
    if duration is not None and (isinstance(duration, bool) or not isinstance(duration, (int, float)) or duration <= 0):
        raise ValueError(f"{where}: duration must be a positive number of seconds, got {duration!r}")
    flags = {}
    for k in ("imu_noise", "camera_noise"):
        flags[k] = entry.get(k, True)
        if not isinstance(flags[k], bool):
            raise ValueError(f"{where}: {k} must be true or false, got {flags[k]!r}")  # noqa: TRY004 - a user-facing spec error
    stem = name or (scen + (f"-d{duration:g}" if duration is not None else ""))
    return [DatasetSpec(_label(f"{stem}-s{s}"), scenario=scen, seed=s,
                        duration=None if duration is None else float(duration), window=window, **flags)
            for s in seeds]


def _grid(grid, where: str) -> dict[str, list]:
    if grid is None:
        return {}
    if not isinstance(grid, dict):
        raise ValueError(f"{where}: grid must be a mapping of section.key to a list of values, got {grid!r}")  # noqa: TRY004 - a user-facing spec error
    out = {}
    for k, v in grid.items():
        values = v if isinstance(v, list) else [v]
        if not values:
            raise ValueError(f"{where}: grid {k} has no values")
        out[str(k)] = values
    return out


def spec_from_dict(d, source: str, base_dir: str = ".") -> Spec:
    if not isinstance(d, dict):
        raise ValueError(f"{source}: a batch spec is a mapping with 'datasets' (and config, grid, repeats, eval)")  # noqa: TRY004 - a user-facing spec error
    unknown = sorted(set(d) - _SPEC_KEYS)
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {unknown}; known: {sorted(_SPEC_KEYS)}")
    entries = d.get("datasets")
    if not isinstance(entries, list) or not entries:
        raise ValueError(f"{source}: datasets must be a non-empty list")
    datasets = [ds for i, e in enumerate(entries) for ds in _dataset_entries(e, f"{source}: datasets[{i}]", base_dir)]
    dup = sorted(x for x, n in Counter(ds.label for ds in datasets).items() if n > 1)
    if dup:
        raise ValueError(f"{source}: datasets {dup} appear twice: give them distinct 'name's")
    cfg = d.get("config")
    if isinstance(cfg, str):
        base = load_config(_path(cfg, base_dir, f"{source}: config")).to_dict()
    else:
        base = PipelineConfig.from_dict(cfg, f"{source}: config").to_dict()
    repeats = d.get("repeats", 1)
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"{source}: repeats must be a positive integer, got {repeats!r}")
    ev = d.get("eval") or {}
    if not isinstance(ev, dict) or set(ev) - _EVAL_KEYS:
        raise ValueError(f"{source}: eval takes {sorted(_EVAL_KEYS)}, got {ev!r}")
    from previo.eval.metrics import ALIGNMENTS

    ev = {"align": ev.get("align", "se3"), "max_diff": ev.get("max_diff", 0.01)}
    if ev["align"] not in ALIGNMENTS:
        raise ValueError(f"{source}: eval.align must be one of {list(ALIGNMENTS)}, got {ev['align']!r}")
    if isinstance(ev["max_diff"], bool) or not isinstance(ev["max_diff"], (int, float)) or ev["max_diff"] <= 0:
        raise ValueError(f"{source}: eval.max_diff must be a positive number of seconds, got {ev['max_diff']!r}")
    spec = Spec(source, datasets, base, _grid(d.get("grid"), source), repeats, ev)
    spec.settings()  # every grid point validated now
    return spec


def load_spec(path) -> Spec:
    path = os.fspath(path)
    data = read_yaml_file(path, "batch spec")
    return spec_from_dict(data, path, os.path.dirname(os.path.abspath(path)))


def parse_set(text: str) -> tuple[str, list[Any]]:
    """`--set KEY=V1,V2`: each value read as YAML (10 -> int, 0.5 -> float, true -> bool, huber -> str)."""
    key, sep, values = text.partition("=")
    if not sep or not key.strip() or not values.strip():
        raise ValueError(f"--set {text!r}: expected KEY=V1,V2,... (e.g. backend.window=10,20)")
    return key.strip(), [yaml.safe_load(v) for v in values.split(",")]


def spec_from_args(datasets: list[str], sets: list[str], config: str | None, repeats: int,
                   seeds: str | None, duration: float | None) -> Spec:
    """The short form: DATASET is a path or sim:SCENARIO (with --seeds, --duration)."""
    if (seeds or duration is not None) and not any(ds.startswith("sim:") for ds in datasets):
        raise ValueError("--seeds and --duration are for simulated datasets (sim:SCENARIO); none is given")
    entries: list[Any] = []
    for ds in datasets:
        if ds.startswith("sim:"):
            e: dict[str, Any] = {"scenario": ds[4:], "seeds": seeds or "0-0"}
            if duration is not None:
                e["duration"] = duration
            entries.append(e)
        else:
            entries.append({"path": os.path.abspath(ds)})
    d: dict[str, Any] = {"datasets": entries, "grid": dict(parse_set(s) for s in sets), "repeats": repeats}
    if config:
        d["config"] = os.path.abspath(config)
    return spec_from_dict(d, "command line")
