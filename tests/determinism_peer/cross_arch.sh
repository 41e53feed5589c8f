#!/usr/bin/env bash
# Cross-architecture determinism test, x86-64 <-> aarch64 (issue 18; DESIGN.md section 3).
#   usage: cross_arch.sh MAIN_BUILD_DIR        (ctest: determinism.cross_arch)
# 1. Installs the cross toolchain, qemu-user and the arm64 libraries (scripts/cross_deps.sh); where
#    they cannot be installed it prints why and exits 77 (ctest SKIP_RETURN_CODE).
# 2. Builds the peer (sim/, record/, staplesim-peer-verify, staplesim-peer-record) for aarch64 with
#    cmake/toolchain-aarch64.cmake, -O2 like the main build, and checks -ffp-contract=off reached it.
# 3. x86-64 -> aarch64: the main build's recording of the shipped expert session (the one shared
#    by the tests, tests/tools/expert_session.sh); under qemu-aarch64 the peer verifies (a) an
#    excerpt (`staplesim excerpt`) around the forceps' grasp: from the checkpoint before it to 1 s
#    after it (1.2-2.2 thousand steps: tool contact, the grasp constraint, the rim lifted) and (b)
#    an excerpt from before the fire to after the join, times read from the session's events table
#    (not hard-coded: the trajectory and the physics change). Both must be bit for bit without
#    --force, with the architecture noted.
# 4. aarch64 -> x86-64: the peer records the first second of the same session under qemu (the
#    initial state built on aarch64 and 1000 steps); the main build's `staplesim replay` must verify
#    it bit for bit without --force.
# Emulated stepping is 30-50x slower than native (a step of the tissue model costs ~1 ms natively),
# so the emulated windows are these few thousand steps; with CROSS_ARCH_FULL=1 (by hand, not in
# CI: tens of CPU-minutes) (a) verifies the whole session from step 0 and (4) records 4 s.
# 5. The emulated verifier reports a divergence (a tampered hash) at once, with one worker: it
#    detects qemu-user itself (record::emulation(): the host's /proc/cpuinfo shows through). (a)
#    and (b) pass --jobs 1 anyway, so a qemu that hides the host does not make them crawl.
# Wall time: printed at the end (most of it emulated stepping); check (a) runs in the background
# while the others run.
set -euo pipefail
main_build=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
t_start=$(date +%s)
say() { echo "cross_arch: [$(( $(date +%s) - t_start )) s] $*"; }
fail() { echo "cross_arch: FAIL: $*" >&2; exit 1; }
# run LOG CMD...: runs CMD with its output in LOG; its exit code in $code.
run() { local log=$1; shift; set +e; "$@" >"$log" 2>&1; code=$?; set -e; }

if ! out=$(bash "$src/scripts/cross_deps.sh" 2>&1); then
  echo "$out" | tail -5
  say "SKIPPED: the aarch64 cross packages cannot be installed here (scripts/cross_deps.sh)"
  exit 77
fi
command -v qemu-aarch64 >/dev/null || { say "SKIPPED: qemu-aarch64 not found"; exit 77; }
qemu=(qemu-aarch64)

# --- the aarch64 peer build ------------------------------------------------------------------
peer="$main_build/peer-aarch64"
export CCACHE_BASEDIR="$src"
cmake -S "$src" -B "$peer" -DCMAKE_TOOLCHAIN_FILE="$src/cmake/toolchain-aarch64.cmake" \
      -DSTAPLESIM_ONLY_SIM=ON -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$peer" --target staplesim-peer-verify staplesim-peer-record -j"$(nproc)" >/dev/null
file_out=$(file -b "$peer/staplesim-peer-verify" 2>/dev/null || echo "?")
case "$file_out" in *aarch64*|\?) ;; *) fail "the peer verifier is not an aarch64 binary: $file_out" ;; esac
# aarch64 has fused multiply-add in its baseline: g++ contracts a*b+c into it unless told not to.
grep -q -- "-ffp-contract=off" "$peer/CMakeFiles/staplesim_sim.dir/flags.make" ||
  fail "-ffp-contract=off did not reach the aarch64 build of sim/"
say "aarch64 peer built (packages included)"

work="$main_build/cross_arch"
rm -rf "$work" && mkdir -p "$work"
# The expert session recorded by the main x86-64 build: the one shared with the other tests (recorded
# once per build: tests/tools/expert_session.sh, ctest fixture sessions.expert). Never modified here.
db=$(bash "$src/tests/tools/expert_session.sh" "$main_build")
st="$main_build/staplesim"
scene="$src/sessions/side_to_side.json"
traj="$src/sessions/expert.trajectory.json"

# --- x86-64 -> aarch64 -----------------------------------------------------------------------
meta() { sqlite3 "$1" "SELECT value FROM meta WHERE key = '$2'"; }
steps=$(meta "$db" steps)
dt=$(meta "$db" dt)
[ -n "$steps" ] && [ -n "$dt" ] || fail "the recording has no meta steps/dt"
first_step() { sqlite3 "$db" "SELECT min(step) FROM events WHERE kind = '$1'"; }
fire=$(first_step fire); split=$(first_step split); join=$(first_step join); grasp=$(first_step grasp)
[ -n "$fire" ] && [ -n "$split" ] && [ -n "$join" ] && [ -n "$grasp" ] ||
  fail "the expert session has no grasp/fire/split/join (grasp '$grasp', fire '$fire', split '$split', join '$join')"
say "recorded on x86-64: $steps steps; grasp at step $grasp, fire $fire, split $split, join $join (dt $dt s)"
full=${CROSS_ARCH_FULL:-0}

check_verified() {  # LOG WHAT: bit for bit, architecture noted, no refusal
  grep -q "^bit-for-bit: " "$1" || { cat "$1"; fail "$2 did not verify bit for bit on aarch64"; }
  grep -q "note: architecture: recorded on Linux x86_64, verified on Linux aarch64" "$1" ||
    { cat "$1"; fail "$2: the architecture note is missing next to the verdict"; }
  say "$2: $(grep '^bit-for-bit: ' "$1")"
}

# (a) in the background (one emulated thread): the other checks use the second core. The excerpt
# around the grasp: from 0.2 s before it (the excerpt starts at the checkpoint at or before that) to
# 1 s after it; CROSS_ARCH_FULL=1: the whole session from step 0.
if [ "$full" = 1 ]; then
  a_db=$db; a_what="x86-64 recording, the whole session"
else
  g_from=$(python3 -c "print(max(0.0, $grasp * $dt - 0.2))")
  g_to=$(python3 -c "print(min($steps * $dt, $grasp * $dt + 1.0))")
  a_db="$work/grasp.db"
  "$st" excerpt "$db" --from "$g_from" --to "$g_to" --out "$a_db" >/dev/null
  [ "$(sqlite3 "$a_db" "SELECT count(*) FROM events WHERE kind = 'grasp'")" -ge 1 ] ||
    fail "the excerpt $g_from..$g_to s holds no 'grasp' event"
  a_what="x86-64 excerpt $g_from..$g_to s (grasp)"
fi
"${qemu[@]}" "$peer/staplesim-peer-verify" --jobs 1 "$a_db" >"$work/verify_a.log" 2>&1 &
pid_a=$!
trap 'kill "$pid_a" 2>/dev/null || true' EXIT

# (b) an excerpt around fire, split and join: from 0.2 s before the first to 0.5 s after the last
from_t=$(python3 -c "print(max(0.0, min($fire, $split, $join) * $dt - 0.2))")
to_t=$(python3 -c "print(min($steps * $dt, max($fire, $split, $join) * $dt + 0.5))")
ex="$work/fire_split_join.db"
"$st" excerpt "$db" --from "$from_t" --to "$to_t" --out "$ex" >/dev/null
for k in fire split join; do
  n=$(sqlite3 "$ex" "SELECT count(*) FROM events WHERE kind = '$k'")
  [ "$n" -ge 1 ] || fail "the excerpt $from_t..$to_t s holds no '$k' event"
done
run "$work/verify_excerpt.log" "${qemu[@]}" "$peer/staplesim-peer-verify" --jobs 1 "$ex"
[ "$code" -eq 0 ] || { cat "$work/verify_excerpt.log"; fail "fire/split/join excerpt: the aarch64 verifier exited $code"; }
check_verified "$work/verify_excerpt.log" "x86-64 excerpt $from_t..$to_t s (fire, split, join)"

# --- emulation detected, divergence reported at once -----------------------------------------
bad="$work/tampered.db"
cp "$db" "$bad"
# Flip one byte of the recorded hash of step 300 (hash_runs: 8 bytes per step, little-endian).
python3 - "$bad" <<'EOF' || fail "could not tamper the hash of step 300 (hash_runs changed?)"
import sqlite3, sys
c = sqlite3.connect(sys.argv[1])
first, blob = c.execute("SELECT first_step, hashes FROM hash_runs WHERE first_step <= 300 AND 300 < first_step + count").fetchone()
b = bytearray(blob)
b[8 * (300 - first)] ^= 0x01
c.execute("UPDATE hash_runs SET hashes = ? WHERE first_step = ?", (bytes(b), first))
c.commit()
EOF
run "$work/verify_tampered.log" "${qemu[@]}" "$peer/staplesim-peer-verify" --seconds 1 "$bad"
[ "$code" -eq 3 ] || { cat "$work/verify_tampered.log"; fail "a tampered hash: exit $code, expected 3"; }
grep -q "^running emulated (.*): one worker" "$work/verify_tampered.log" ||
  { cat "$work/verify_tampered.log"; fail "the verifier did not detect that it runs under qemu-user"; }
grep -q "^divergence found at step 300 " "$work/verify_tampered.log" ||
  { cat "$work/verify_tampered.log"; fail "the divergence at step 300 was not reported as found"; }
say "tampered hash at step 300: reported at once, exit 3, emulation detected"

# --- aarch64 -> x86-64 -----------------------------------------------------------------------
adb="$work/expert_aarch64.db"
rec_s=1; [ "$full" = 1 ] && rec_s=4
run "$work/record_aarch64.log" "${qemu[@]}" "$peer/staplesim-peer-record" --scene "$scene" --input "$traj" \
    --seconds "$rec_s" --out "$adb"
[ "$code" -eq 0 ] || { cat "$work/record_aarch64.log"; fail "the aarch64 recorder exited $code"; }
[ "$(meta "$adb" build_system)" = "Linux aarch64" ] ||
  fail "the aarch64 recording does not say it was recorded on Linux aarch64"
run "$work/replay_aarch64.log" "$st" replay "$adb"
[ "$code" -eq 0 ] || { cat "$work/replay_aarch64.log"; fail "staplesim replay of the aarch64 recording exited $code"; }
n2=$(python3 -c "print(round($rec_s / $(meta "$adb" dt)))")
[ "$(meta "$adb" steps)" = "$n2" ] || fail "the aarch64 recording holds $(meta "$adb" steps) steps, not $n2"
grep -q "^bit-for-bit: $n2 steps" "$work/replay_aarch64.log" ||
  { cat "$work/replay_aarch64.log"; fail "the aarch64 recording did not verify bit for bit on x86-64"; }
grep -q "architecture: recorded on Linux aarch64, verified on Linux x86_64" "$work/replay_aarch64.log" ||
  { cat "$work/replay_aarch64.log"; fail "staplesim replay does not note the architecture"; }
say "aarch64 recording, $rec_s s: $(grep '^bit-for-bit: ' "$work/replay_aarch64.log") on x86-64"

set +e; wait "$pid_a"; code=$?; set -e
trap - EXIT
[ "$code" -eq 0 ] || { cat "$work/verify_a.log"; fail "$a_what: the aarch64 verifier exited $code"; }
check_verified "$work/verify_a.log" "$a_what"
if [ "$full" = 1 ]; then
  grep -q "^bit-for-bit: $steps steps (from step 0)" "$work/verify_a.log" ||
    { cat "$work/verify_a.log"; fail "$a_what: not the $steps steps from step 0"; }
else
  a_n=$(sqlite3 "$a_db" "SELECT count(*) FROM hashes")
  grep -q "^bit-for-bit: $a_n steps" "$work/verify_a.log" ||
    { cat "$work/verify_a.log"; fail "$a_what: not the excerpt's $a_n steps"; }
  [ "$a_n" -ge 1000 ] || fail "$a_what: only $a_n steps"
fi
say "passed in $(( $(date +%s) - t_start )) s"
