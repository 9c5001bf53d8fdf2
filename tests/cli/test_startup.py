"""`previo --help` and `--version` answer without loading the numerical stack (numpy, the compiled core,
the pipeline, scipy), which took over a second per call; only the chosen subcommand's module is imported.
(Speed is measured in the README, not asserted: these check the property that makes it fast.)"""

import os
import pathlib
import subprocess
import sys

import previo
import pytest

HEAVY = ("numpy", "scipy", "previo._core", "previo.pipeline", "matplotlib", "cv2")

PROBE = """
import sys
from previo.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
print("LOADED", *[m for m in {heavy!r} if m in sys.modules])
"""


def loaded(argv):
    r = subprocess.run([sys.executable, "-c", PROBE.format(argv=argv, heavy=HEAVY)], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(pathlib.Path(previo.__file__).parents[1])), check=False)
    assert r.returncode == 0, r.stderr
    return r.stdout, r.stdout.split("LOADED")[1].split()


@pytest.mark.parametrize("argv", [["--help"], ["--version"], []])
def test_help_and_version_load_nothing_heavy(argv):
    out, heavy = loaded(argv)
    assert heavy == [], f"previo {' '.join(argv)} imported {heavy}"
    if argv == ["--version"]:
        assert out.startswith("previo 0.1.0")
    if argv == ["--help"]:
        for name in ("run", "demo", "eval", "report", "reproduce", "bench", "sim", "info"):
            assert f"    {name}" in out


def test_a_subcommand_still_gets_its_own_options():
    out, _ = loaded(["reproduce", "--help"])
    assert "martinelli-ekf" in out and "liu-table1" in out


def test_the_run_command_and_the_pipeline_do_not_import_tqdm():
    """Progress bars import tqdm only when shown (previo.datasets.csvio.progress_bar): ~20 ms of a run's start."""
    code = "import sys, previo.commands.run, previo.pipeline; print('tqdm' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False,
                       env=dict(os.environ, PYTHONPATH=str(pathlib.Path(previo.__file__).parents[1])))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"
