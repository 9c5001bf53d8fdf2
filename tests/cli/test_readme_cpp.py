"""The README's C++ instructions work after a plain `pip install .`: they install cmeel-eigen before anything
uses it (`pip install .` builds against a private copy in its isolated build environment), and their
configure line finds Eigen with nothing else given."""

import pathlib
import re
import shlex
import shutil
import subprocess


REPO = pathlib.Path(__file__).resolve().parents[2]


def cpp_block() -> list[str]:
    readme = (REPO / "README.md").read_text()
    block = next(b for b in re.findall(r"```bash\n(.*?)```", readme, re.DOTALL) if "cmake -S . -B build/core" in b)
    return [ln.split("#")[0].strip() for ln in block.splitlines() if ln.split("#")[0].strip()]


def test_cmeel_eigen_is_installed_before_it_is_used():
    lines = cpp_block()
    first_use = next(i for i, ln in enumerate(lines) if "cmeel" in ln and not ln.startswith("pip install"))
    assert any(ln == "pip install cmeel-eigen" for ln in lines[:first_use]), lines


def test_the_configure_line_finds_eigen(tmp_path):
    assert shutil.which("cmake"), "no cmake on PATH: the README's C++ build (and scripts/test.sh) needs it"
    line = next(ln for ln in cpp_block() if ln.startswith("cmake -S . -B build/core"))
    args = [a.replace("$PWD/build", str(tmp_path)).replace("build/core", str(tmp_path / "core"))
            for a in shlex.split(line)]
    r = subprocess.run(args, cwd=REPO, capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert re.search(r"previo: Eigen 3\.4\.\d+ from ", r.stdout)
    config = (tmp_path / "core" / "cpp" / "previoConfig.cmake").read_text()
    assert re.search(r'find_dependency\(Eigen3 3\.4 NO_MODULE HINTS "/.+"\)', config)  # the build's Eigen
