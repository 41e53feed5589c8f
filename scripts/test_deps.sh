#!/usr/bin/env bash
# Packages only the tests need (scripts/test.sh runs this before ctest): Debian's chromium, for the
# headless-browser test of the debrief report (tests/scoring/report_test.cpp; it skips with a
# message where chromium is missing). Safe to run twice; a failed install only costs that test.
set -uo pipefail
PKGS=(chromium parallel)  # parallel: the GNU parallel study recipe (tests/study/study_cli_test.cpp)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "staplesim: installing test packages: ${missing[*]}" >&2
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq || true
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2 ||
    echo "staplesim: could not install ${missing[*]}; the report browser test will be skipped" >&2
fi
exit 0
