"""Every file path that the docs, the README and the code's comments cite exists in the repository: paths
from the repository root (docs/..., python/..., cpp/..., bench/..., tests/..., scripts/..., tools/...,
examples/...) and C++ headers and sources cited by their layer (graph/problem.h, imu/imu_factor.cc,
previo/vision/landmark.h). Data paths (../shared/data, dataset layouts such as mav0/imu0/sensor.yaml)
and third-party headers are not files of the repository and are not checked."""

from __future__ import annotations

import pathlib
import re
import subprocess

REPO = pathlib.Path(__file__).resolve().parents[2]
TOP = ("docs", "python", "cpp", "bench", "tests", "scripts", "tools", "examples", "cmake")
LAYERS = ("geometry", "imu", "vision", "graph", "init", "naive", "linalg", "filter")
PATH = re.compile(r"(?<![\w/.-])((?:previo/)?[\w-]+(?:/[\w.-]+)+\.(?:md|py|h|cc|sh|cmake|yaml|toml))")


def candidates(path: str) -> list[pathlib.Path]:
    first = path.split("/")[0]
    if first in TOP:
        return [REPO / path]
    if path.startswith("previo/") and path.split("/")[1] in LAYERS:
        return [REPO / "cpp" / "include" / path]
    if first in LAYERS:
        return [REPO / "cpp" / "include" / "previo" / path, REPO / "cpp" / "src" / path, REPO / "cpp" / "tests" / path,
                REPO / "python" / "previo" / path]
    return []  # not a path of the repository (data layouts, third-party headers)


def cited_paths(files) -> dict[str, list[str]]:
    missing: dict[str, list[str]] = {}
    for f in files:
        for i, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            for p in PATH.findall(line):
                c = candidates(p.rstrip("."))
                if c and not any(x.exists() for x in c):
                    where = f.relative_to(REPO) if f.is_relative_to(REPO) else f.name
                    missing.setdefault(p, []).append(f"{where}:{i}")
    return missing


def tracked_files() -> list[pathlib.Path]:
    out = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    return [REPO / f for f in out if f.endswith((".md", ".py", ".h", ".cc", ".sh", ".cmake"))]


def test_every_cited_path_exists():
    files = tracked_files()
    assert len(files) > 200 and (REPO / "docs" / "conventions.md") in files
    missing = cited_paths(files)
    assert not missing, f"cited paths that do not exist: {missing}"


def test_a_missing_citation_is_found(tmp_path):
    f = tmp_path / "x.md"
    gone_doc, gone_header = "docs/" + "nowhere.md", "graph/" + "nowhere.h"  # not cited by this file itself
    f.write_text(f"see docs/conventions.md and graph/problem.h, not {gone_doc} or {gone_header};\n"
                 "data: mav0/imu0/sensor.yaml, <nanobind/stl/map.h>\n")
    assert cited_paths([f]) == {gone_doc: ["x.md:1"], gone_header: ["x.md:1"]}
