#!/usr/bin/env bash
# The whole test suite, from a fresh machine: installs previo with its test extras from one build that
# also holds the C++ unit tests (GoogleTest from Debian's libgtest-dev when missing), lints and type-checks
# the Python sources (ruff, mypy: the quick stage, before the long ones), runs the C++ tests (ctest),
# builds the C++ example against the core installed from that same build, then runs pytest against the
# installed package. One line per stage with the time elapsed; a failing stage prints its log's tail.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
mkdir -p build
start=$SECONDS
stage() { echo "== [$((SECONDS - start)) s] $*"; }
# logged LOG CMD...: CMD's output goes to LOG; on failure the last lines of LOG are printed.
logged() {
  local log=$1; shift
  if ! "$@" > "$log" 2>&1; then
    echo "FAILED: $* (last lines of $log):"
    tail -n 40 "$log"
    exit 1
  fi
}

if [ ! -f /usr/include/gtest/gtest.h ]; then
  stage "installing libgtest-dev (GoogleTest)"
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq libgtest-dev
fi

# The wheel's build directory (build/wheel) also builds the C++ tests: the core is compiled once.
stage "pip install .[test] (builds the core, the Python module and the C++ tests; log: build/pip.log)"
logged build/pip.log python -m pip install -v --disable-pip-version-check ".[test]" \
  -C build-dir=build/wheel -C cmake.define.PREVIO_BUILD_TESTS=ON

stage "ruff and mypy over python/previo (config: pyproject.toml)"
python -m ruff check python/previo
logged build/mypy.log python -m mypy
tail -n 1 build/mypy.log

stage "C++ unit tests (ctest; log: build/ctest.log)"
logged build/ctest.log ctest --test-dir build/wheel --output-on-failure -j2
tail -n 3 build/ctest.log

stage "C++ example against the installed core (find_package(previo); log: build/example.log)"
eigen_prefix="$(python -m cmeel cmake)"
logged build/example.log bash -c "
  cmake --install build/wheel --component cpp --prefix '$root/build/install' &&
  cmake -S examples/embed -B build/example -DCMAKE_PREFIX_PATH='$root/build/install;$eigen_prefix' &&
  cmake --build build/example"
build/example/previo_embed_example

stage "pytest"
cd /tmp
python -m pytest "$root/tests" -q -p no:cacheprovider "$@"
stage "done"
