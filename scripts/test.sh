#!/usr/bin/env bash
# The whole test suite: installs if needed (scripts/bootstrap.sh), then the quality
# gates (scripts/lint.sh: ruff, clang-format, mypy), the C++ tests (ctest on the build
# tree of the install), the SLAM race test under ThreadSanitizer, and the Python tests
# (pytest on the installed package). Exits non-zero when any fails.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
venv="${MAVCORE_VENV:-$root/.venv}"
status=0
echo "== quality gates (scripts/lint.sh) =="
MAVCORE_VENV="$venv" bash scripts/lint.sh || status=1
echo "== C++ tests (ctest) =="
ctest --test-dir build/release --output-on-failure -j2 || status=1
echo "== race detector: SLAM tracking and mapping threads under ThreadSanitizer =="
# A separate tree with only the SLAM race test, built with -fsanitize=thread.
cmake -S . -B build/tsan -G Ninja -DMAVCORE_TSAN=ON -DMAVCORE_BUILD_TESTS=ON \
  -DMAVCORE_BUILD_PYTHON=OFF -DMAVCORE_BUILD_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
if cmake --build build/tsan -j2 --target slam_race_test >/dev/null; then
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" build/tsan/cpp/slam/slam_race_test || status=1
else
  echo "ThreadSanitizer build failed"; status=1
fi
echo "== Python tests (pytest) =="
"$venv/bin/python" -m pytest tests -n 2 -q || status=1
exit "$status"
