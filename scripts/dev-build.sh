#!/usr/bin/env bash
# Developer build: one shared CMake tree in build/dev (tests and benchmarks on), the
# extension copied into python/mavcore so that `python -c "import mavcore"` works
# with python/ on the path. A lock serializes concurrent builds of the same tree.
#   scripts/dev-build.sh [target ...]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
py="${MAVCORE_PYTHON:-$root/.venv/bin/python}"
build="$root/build/dev"
mkdir -p "$build"
exec 9>"$build/.lock"
flock 9
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$root" -B "$build" -G Ninja \
    -DCMAKE_MAKE_PROGRAM="$(dirname "$py")/ninja" \
    -DMAVCORE_BUILD_TESTS=ON -DMAVCORE_BUILD_BENCHMARKS=ON -DMAVCORE_INPLACE=ON \
    -Dpybind11_DIR="$("$py" -m pybind11 --cmakedir)" -DPython_EXECUTABLE="$py"
fi
if [ "$#" -gt 0 ]; then
  cmake --build "$build" -j2 --target "$@"
else
  cmake --build "$build" -j2
fi
