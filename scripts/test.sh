#!/usr/bin/env bash
# The whole test suite: installs if needed (scripts/bootstrap.sh), then the C++ tests
# (ctest on the build tree of the install) and the Python tests (pytest on the
# installed package). Exits non-zero when any test fails.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
venv="${MAVCORE_VENV:-$root/.venv}"
status=0
echo "== C++ tests (ctest) =="
ctest --test-dir build/release --output-on-failure -j2 || status=1
echo "== Python tests (pytest) =="
"$venv/bin/python" -m pytest tests -n 2 -q || status=1
exit "$status"
