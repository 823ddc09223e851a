#!/usr/bin/env bash
# The whole test suite: installs if needed (scripts/bootstrap.sh), then the quality
# gates (scripts/lint.sh: ruff, clang-format, mypy), the C++ tests (ctest, under
# AddressSanitizer + UndefinedBehaviorSanitizer), the race test under ThreadSanitizer
# and the Python tests (pytest on the installed package). Exits non-zero when any
# fails.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
venv="${MAVCORE_VENV:-$root/.venv}"
status=0
echo "== quality gates (scripts/lint.sh) =="
MAVCORE_VENV="$venv" bash scripts/lint.sh || status=1
# The sanitizer trees: optimized, with line tables only (-g1: function names and lines
# in the reports, without the full debug information that slows the compile).
# Unity builds (as the install's, see pyproject.toml): 6 sources per translation unit.
sanitizer_build=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG"
                 -DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=6)
echo "== C++ tests (ctest) under AddressSanitizer + UndefinedBehaviorSanitizer =="
# Every gtest binary in its own tree (the install's build/release has no tests: the
# C++ tests are compiled once, instrumented); any report fails the test (no
# recovery). Each binary runs as 2 shards (MAVCORE_TEST_SHARDS): the ray-cast rooms
# its tests share are rendered once per shard, not once per test.
start=$SECONDS
cmake -S . -B build/asan -G Ninja -DMAVCORE_ASAN=ON -DMAVCORE_BUILD_TESTS=ON -DMAVCORE_TEST_SHARDS=2 \
  -DMAVCORE_BUILD_PYTHON=OFF -DMAVCORE_BUILD_BENCHMARKS=OFF "${sanitizer_build[@]}" >/dev/null
if cmake --build build/asan -j2 >/dev/null; then
  ASAN_OPTIONS="detect_leaks=1 abort_on_error=0" UBSAN_OPTIONS="print_stacktrace=1" \
    ctest --test-dir build/asan --output-on-failure -j2 || status=1
else
  echo "AddressSanitizer build failed"; status=1
fi
echo "(AddressSanitizer step: $((SECONDS - start)) s)"
echo "== race detector: SLAM threads, saves and the maps under ThreadSanitizer =="
# A separate tree with only the race test, built with -fsanitize=thread.
start=$SECONDS
cmake -S . -B build/tsan -G Ninja -DMAVCORE_TSAN=ON -DMAVCORE_BUILD_TESTS=ON \
  -DMAVCORE_BUILD_PYTHON=OFF -DMAVCORE_BUILD_BENCHMARKS=OFF "${sanitizer_build[@]}" >/dev/null
if cmake --build build/tsan -j2 --target slam_race_test >/dev/null; then
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" build/tsan/cpp/slam/slam_race_test || status=1
else
  echo "ThreadSanitizer build failed"; status=1
fi
echo "(ThreadSanitizer step: $((SECONDS - start)) s)"
echo "== Python tests (pytest) =="
"$venv/bin/python" -m pytest tests -n 2 --dist loadgroup -q || status=1
exit "$status"
