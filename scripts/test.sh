#!/usr/bin/env bash
# The whole test suite, from a fresh machine: installs previo with its test extras, builds and runs the
# C++ unit tests (ctest, GoogleTest from Debian's libgtest-dev when missing), builds the C++ example
# against the installed core, then runs pytest against the installed package.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

echo "== pip install .[test]"
python -m pip install -q --disable-pip-version-check ".[test]" -C build-dir=build/wheel

if [ ! -f /usr/include/gtest/gtest.h ]; then
  echo "== installing libgtest-dev (GoogleTest)"
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq libgtest-dev
fi

eigen_prefix="$(python -m cmeel cmake)"
echo "== C++ unit tests"
cmake -S . -B build/ctest -DPREVIO_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_PREFIX_PATH="$eigen_prefix" -DCMAKE_INSTALL_PREFIX="$root/build/install" > build/ctest.log
cmake --build build/ctest -j2 >> build/ctest.log
ctest --test-dir build/ctest --output-on-failure -j2

echo "== C++ example against the installed core (find_package(previo))"
cmake --install build/ctest > /dev/null
cmake -S examples/embed -B build/example -DCMAKE_PREFIX_PATH="$root/build/install;$eigen_prefix" > /dev/null
cmake --build build/example > /dev/null
build/example/previo_embed_example

echo "== pytest"
cd /tmp
python -m pytest "$root/tests" -q -p no:cacheprovider "$@"
