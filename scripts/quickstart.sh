#!/usr/bin/env bash
# Installs everything (scripts/bootstrap.sh) and runs mavcore's main job on the
# embedded default data, printing where its outputs are.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
venv="${MAVCORE_VENV:-$root/.venv}"
"$venv/bin/mavcore" demo --out "${MAVCORE_OUT:-$root/out/demo}"
