#!/usr/bin/env bash
# Developer install: mavcore installed *editable* into a virtual environment, so that
# Python runs the working tree's python/mavcore and every `import mavcore` first
# rebuilds whatever C++ changed (scikit-build-core editable.rebuild, build tree in
# build/editable). pytest then tests the working tree, not an installed copy.
#   MAVCORE_VENV=/path/to/venv scripts/dev-install.sh   (default: .venv)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
venv="${MAVCORE_VENV:-$root/.venv}"
if [ ! -x "$venv/bin/python" ]; then
  bash scripts/install-system-deps.sh
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --upgrade pip
# The build requirements in the environment itself: a rebuild on import cannot use the
# temporary environment of an isolated build.
"$venv/bin/python" -m pip install -q "scikit-build-core>=0.10" "pybind11>=2.10" "pybind11-stubgen>=2.5" ninja "cmake>=3.18"
"$venv/bin/python" -m pip install -q --no-build-isolation \
  -C editable.rebuild=true \
  -C build-dir=build/editable \
  -C cmake.define.MAVCORE_BUILD_TESTS=OFF \
  -C cmake.define.MAVCORE_BUILD_BENCHMARKS=OFF \
  -e "$root[dev]"
echo "mavcore installed editable in $venv: edit, then run $venv/bin/python -m pytest tests"
