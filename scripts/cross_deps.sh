#!/usr/bin/env bash
# Installs (only) what the aarch64 cross build of the determinism peer needs (Debian 12):
# the cross toolchain, qemu-user to run its binaries, and the arm64 multiarch libraries it links
# (SQLite, zlib, assimp; Eigen and nlohmann-json are architecture-independent headers).
# Safe to run twice. Refuses (exit 5) when apt would remove an installed package to do it (a
# multiarch version skew between amd64 and arm64), so the host build is never broken for it.
# usage: scripts/cross_deps.sh [--check]   (--check: exit 0 if everything is there, 5 if not)
set -euo pipefail
PKGS=(crossbuild-essential-arm64 qemu-user libsqlite3-dev:arm64 zlib1g-dev:arm64 libassimp-dev:arm64
      libeigen3-dev nlohmann-json3-dev)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
[ "${1:-}" = "--check" ] && { echo "cross_deps: missing ${missing[*]}" >&2; exit 5; }
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo -n"; else SUDO=; fi
echo "cross_deps: installing ${missing[*]}" >&2
apt_opts=(-o DPkg::Lock::Timeout=600 -qq)   # other builds may hold the dpkg lock for a while
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  $SUDO dpkg --add-architecture arm64
fi
$SUDO apt-get "${apt_opts[@]}" update >&2 || { echo "cross_deps: apt-get update failed" >&2; exit 5; }
# Dry run first: a skewed arm64 library version would make apt remove its amd64 twin.
plan=$(DEBIAN_FRONTEND=noninteractive apt-get -s "${apt_opts[@]}" install --no-install-recommends "${missing[@]}" 2>&1) || {
  echo "cross_deps: apt cannot install ${missing[*]}:" >&2; echo "$plan" | tail -5 >&2; exit 5; }
if echo "$plan" | grep -q '^Remv '; then
  echo "cross_deps: installing would remove packages; not doing it:" >&2
  echo "$plan" | grep '^Remv ' >&2
  exit 5
fi
DEBIAN_FRONTEND=noninteractive $SUDO apt-get "${apt_opts[@]}" install -y --no-install-recommends "${missing[@]}" >&2 ||
  { echo "cross_deps: apt-get install failed" >&2; exit 5; }
