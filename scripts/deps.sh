#!/usr/bin/env bash
# Installs (only) the Debian packages staplesim needs that are missing. Safe to run twice.
set -euo pipefail
PKGS=(build-essential cmake pkg-config clang ccache git sqlite3 python3 python3-jsonschema
      libeigen3-dev libsqlite3-dev nlohmann-json3-dev libassimp-dev libosmesa6-dev
      libegl-dev libegl-mesa0 libgl-dev libgl1-mesa-dri libgles-dev libgtest-dev libgmock-dev
      libcli11-dev libpng-dev libbullet-dev)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "staplesim: installing missing packages: ${missing[*]}" >&2
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi
