"""The compiled API is visible to type checkers: mypy checks user code against the shipped stubs."""

import pathlib
import subprocess
import sys
import textwrap

import pytest

import previo
from previo import _core

# An editable (developer) install splits the package between the source tree and site-packages, which
# mypy cannot follow; scripts/test.sh installs it normally, where this runs.
pytestmark = pytest.mark.skipif(
    pathlib.Path(previo.__file__).parent != pathlib.Path(_core.__file__).parent,
    reason="editable install: Python sources and stubs live in different folders")

GOOD = textwrap.dedent("""
    import numpy as np
    import previo
    from previo import _core

    params = previo.ImuParams(1.7e-4, 2e-3, 1.9e-5, 3e-3)
    pim = previo.PreintegratedImu(params)
    pim.integrate_batch(np.zeros((3, 3)), np.zeros((3, 3)), 0.005)
    t: float = pim.delta_t
    core = _core.PreintegratedImu(params, None, None)
    d: float = core.delta_t
""")

BAD = textwrap.dedent("""
    from previo import _core
    params = _core.ImuParams(1.7e-4, 2e-3, 1.9e-5, 3e-3)
    s: str = _core.PreintegratedImu(params, None, None).delta_t
""")


def mypy(code, tmp_path):
    f = tmp_path / "user.py"
    f.write_text(code)
    return subprocess.run([sys.executable, "-m", "mypy", "--no-incremental", "--ignore-missing-imports", str(f)],
                          capture_output=True, text=True, cwd=tmp_path)


def test_mypy_accepts_correct_use(tmp_path):
    r = mypy(GOOD, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_rejects_a_type_error_against_the_stubs(tmp_path):
    r = mypy(BAD, tmp_path)
    assert r.returncode == 1 and "float" in r.stdout and "str" in r.stdout, r.stdout + r.stderr
