#!/usr/bin/env bash
# Quality gates: ruff (lint + format), clang-format and mypy (pydantic plugin, on the
# package with its generated _core.pyi). Exits non-zero when any gate fails; the tools
# are the pinned ones of pyproject.toml's "lint" extra (installed by scripts/bootstrap.sh).
#   scripts/lint.sh [--fix]
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
venv="${MAVCORE_VENV:-$root/.venv}"
bin="$venv/bin"
status=0
if [ "${1:-}" = "--fix" ]; then
  "$bin/ruff" check --fix python tests benchmarks
  "$bin/ruff" format python tests benchmarks
  git ls-files '*.cc' '*.h' | xargs "$bin/clang-format" -i
  exit 0
fi
echo "== ruff check =="
"$bin/ruff" check python tests benchmarks || status=1
echo "== ruff format --check =="
"$bin/ruff" format --check python tests benchmarks || status=1
echo "== clang-format --dry-run --Werror =="
git ls-files '*.cc' '*.h' | xargs "$bin/clang-format" --dry-run --Werror || status=1
echo "== mypy (pydantic plugin; python/mavcore and its _core.pyi) =="
# _core.pyi is generated from the built extension (cpp/bindings/CMakeLists.txt): a dev
# build writes it into python/mavcore, an install next to the installed module.
if [ ! -f python/mavcore/_core.pyi ]; then
  stub="$(cd / && "$bin/python" -c 'import mavcore, pathlib; print(pathlib.Path(mavcore.__file__).parent / "_core.pyi")')"
  if [ -f "$stub" ]; then
    cp "$stub" python/mavcore/_core.pyi
  else
    echo "no generated _core.pyi (build the extension first)"; status=1
  fi
fi
(cd "$root" && "$bin/python" -m mypy --config-file pyproject.toml) || status=1
exit "$status"
