#!/usr/bin/env bash
# Installs everything mavcore needs on a Debian machine: system packages, a virtual
# environment in .venv, and mavcore itself (pip install ., built once in build/release
# with the C++ tests and benchmarks, reused by later runs).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bash scripts/install-system-deps.sh
venv="${MAVCORE_VENV:-$root/.venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --upgrade pip
# Build requirements and test tools first, so that the package build below can run
# without build isolation and reuse build/release between runs.
"$venv/bin/python" -m pip install -q "scikit-build-core>=0.10" "pybind11>=2.10" "pybind11-stubgen>=2.5" ninja
"$venv/bin/python" -m pip install -q --no-build-isolation \
  -C build-dir=build/release \
  -C cmake.define.MAVCORE_BUILD_TESTS=ON \
  -C cmake.define.MAVCORE_BUILD_BENCHMARKS=ON \
  "$root[test,lint]"
echo "mavcore installed in $venv ($("$venv/bin/python" -c 'import mavcore; print(mavcore.__version__)'))"
