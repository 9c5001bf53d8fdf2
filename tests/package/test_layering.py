"""The package's layers import only downward: geometry -> imu -> datasets -> frontend -> backend -> init
-> pipeline (a module of a layer never imports a later one), read from the source's import statements,
lazy imports inside functions included."""

from __future__ import annotations

import ast
import pathlib

ORDER = ["geometry", "imu", "datasets", "frontend", "backend", "init", "pipeline"]
ROOT = pathlib.Path(__file__).resolve().parents[2] / "python" / "previo"
# The one upward import, kept on purpose: ImuParams.from_yaml (the imu layer's API) reads the file
# through the one IMU-yaml reader, which lives with the other sensor.yaml readers (a lazy import).
ALLOWED = {("imu.py", "previo.datasets.calibration")}


def upward_imports(root: pathlib.Path = ROOT) -> list[tuple[str, str]]:
    rank = {name: i for i, name in enumerate(ORDER)}
    found = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        layer = rel.parts[0].removesuffix(".py")
        if layer not in rank:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                parts = name.split(".")
                if parts[0] == "previo" and len(parts) > 1 and rank.get(parts[1], -1) > rank[layer]:
                    found.append((str(rel), name))
    return found


def test_layers_import_only_downward():
    assert ROOT.is_dir() and len(list(ROOT.rglob("*.py"))) > 50  # the source tree, not an empty folder
    bad = [v for v in upward_imports() if v not in ALLOWED]
    assert not bad, f"upward imports (layer order {' -> '.join(ORDER)}): {bad}"


def test_the_check_sees_an_upward_import(tmp_path):
    """The reader finds a planted violation (so an empty result means something)."""
    pkg = tmp_path / "previo"
    (pkg / "backend").mkdir(parents=True)
    (pkg / "backend" / "x.py").write_text("def f():\n    from previo.pipeline.runner import Pipeline\n")
    (pkg / "pipeline").mkdir()
    (pkg / "pipeline" / "y.py").write_text("import previo.backend.vio\n")
    assert upward_imports(pkg) == [("backend/x.py", "previo.pipeline.runner")]
