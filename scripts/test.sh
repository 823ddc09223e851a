#!/usr/bin/env bash
# The whole test suite: installs if needed (scripts/bootstrap.sh), then the quality
# gates (scripts/lint.sh: ruff, clang-format, mypy), the C++ tests (ctest on the build
# tree of the install), the race test under ThreadSanitizer, the C++ tests under
# AddressSanitizer + UndefinedBehaviorSanitizer, and the Python tests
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
# The sanitizer trees: optimized, with line tables only (-g1: function names and lines
# in the reports, without the full debug information that slows the compile).
sanitizer_build=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG")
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
echo "== C++ tests under AddressSanitizer + UndefinedBehaviorSanitizer =="
# Its own tree with the gtest targets only; any report fails the test (no recovery).
start=$SECONDS
cmake -S . -B build/asan -G Ninja -DMAVCORE_ASAN=ON -DMAVCORE_BUILD_TESTS=ON \
  -DMAVCORE_BUILD_PYTHON=OFF -DMAVCORE_BUILD_BENCHMARKS=OFF "${sanitizer_build[@]}" >/dev/null
asan_tests=(features/features_test mapping/mapping_test servo/servo_test slam/slam_race_test
  slam/slam_test)
if cmake --build build/asan -j2 --target "${asan_tests[@]##*/}" >/dev/null; then
  # Each gtest binary runs as one process (not one per test, as ctest does), so the
  # ray-cast rooms its tests share are rendered once, not once per test: the same
  # tests in far less time. Two shards, one per core.
  export ASAN_OPTIONS="detect_leaks=1 abort_on_error=0" UBSAN_OPTIONS="print_stacktrace=1"
  export GTEST_TOTAL_SHARDS=2
  for shard in 0 1; do
    (
      rc=0
      for t in "${asan_tests[@]}"; do
        log="build/asan/shard$shard-${t##*/}.log"
        if ! GTEST_SHARD_INDEX=$shard "build/asan/cpp/$t" --gtest_brief=1 >"$log" 2>&1; then
          echo "ASan/UBSan: build/asan/cpp/$t (shard $shard) failed:"
          tail -n 80 "$log"
          rc=1
        fi
      done
      exit $rc
    ) &
    pids[$shard]=$!
  done
  for shard in 0 1; do wait "${pids[$shard]}" || status=1; done
  unset GTEST_TOTAL_SHARDS ASAN_OPTIONS UBSAN_OPTIONS
else
  echo "AddressSanitizer build failed"; status=1
fi
echo "(AddressSanitizer step: $((SECONDS - start)) s)"
echo "== Python tests (pytest) =="
"$venv/bin/python" -m pytest tests -n 2 -q || status=1
exit "$status"
