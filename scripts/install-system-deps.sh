#!/usr/bin/env bash
# Installs the Debian packages mavcore builds against (idempotent, non-interactive).
# Debian 12 (bookworm) and 13 (trixie) carry all of them under these names.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config git
  python3 python3-venv python3-dev
  libeigen3-dev libopencv-dev libceres-dev liboctomap-dev libvisp-dev
  libgtest-dev libbenchmark-dev
  # tests/net: the TLS tests make their certificates with the openssl command.
  openssl
  # mavcore reproduce: the report's test renders index.html in headless chromium.
  chromium
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -eq 0 ]; then
  echo "system packages: all present"
  exit 0
fi
echo "system packages: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
