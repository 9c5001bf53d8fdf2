"""The keyframe loop (docs/backend.md, "The keyframe loop"): the smoother is built in one place,
`make_smoother`, and the loop uses only the smoother API its docstring lists (so another smoother class
with that API can be built there instead). Read from the source."""

from __future__ import annotations

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2] / "python" / "previo"
LOOP = ROOT / "backend" / "keyframe_loop.py"
API = {"initialize", "add_keyframe", "latest", "history", "causal_history", "latest_covariance", "refine_frame",
       "release_stationary", "num_resets", "num_keyframes", "converge"}


def _calls_of(name: str) -> list[tuple[str, str]]:
    """(file, enclosing function) of every call `name(...)` in the package."""
    found = []
    for path in sorted(ROOT.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Call):
                    f = node.func
                    called = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
                    if called == name:
                        found.append((str(path.relative_to(ROOT)), fn.name))
    return found


def test_the_smoother_is_built_only_by_make_smoother():
    assert _calls_of("FixedLagSmoother") == [("backend/keyframe_loop.py", "make_smoother")]
    assert _calls_of("IncrementalSmoother") == [("backend/keyframe_loop.py", "make_smoother")]


def test_the_loop_uses_only_the_listed_smoother_api():
    """Attributes taken of the smoother (self.smoother, or `sm` bound to it) inside the loop."""
    tree = ast.parse(LOOP.read_text(encoding="utf-8"))
    used = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            v = node.value
            if (isinstance(v, ast.Attribute) and v.attr == "smoother") or (isinstance(v, ast.Name) and v.id == "sm"):
                used.add(node.attr)
    assert {"add_keyframe", "initialize", "latest"} <= used  # the scan sees the loop's calls
    assert used <= API, f"smoother API beyond the documented one: {sorted(used - API)}"
    doc = ast.get_docstring(tree) or ""
    assert all(name in doc for name in API)
