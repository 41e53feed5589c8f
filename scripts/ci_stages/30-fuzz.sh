#!/usr/bin/env bash
# CI stage: the libFuzzer targets (clang++ -fsanitize=fuzzer,address,undefined; tests/fuzz/) run for
# a fixed short time each, two at a time, from the checked-in corpus (tests/fuzz/corpus/<target>/;
# new inputs go to build-san/fuzz-work/, never into the checked-in corpus). A crash, a sanitizer
# report, a leak-free timeout (-timeout) or an input using more than -rss_limit_mb fails the stage;
# the input is in build-san/fuzz-artifacts/ (fix it and add it to tests/fuzz/crashers/<target>/).
# FUZZ_SECONDS (default 30) is the time per target; a longer run is in README "Hardening".
# Builds what it needs (20-sanitizers.sh's build directory) when run alone. Safe to run twice.
set -euo pipefail
cd "$(dirname "$0")/../.."
# Reproducible by default: a fixed seed and a fixed number of runs per target (about 30 s each on the
# 2-core machine), so CI executes the same inputs every time and passes or fails for a reason; a
# time cap only guards a slow machine. FUZZ_SECONDS switches to time-bounded exploratory runs.
seconds=${FUZZ_SECONDS:-120}
seed=${FUZZ_SEED:-1}
explore=${FUZZ_SECONDS:+1}
start=$(date +%s)
if [ ! -x build-san/tests/fuzz/fuzz_session ]; then
  bash scripts/deps.sh
  export CCACHE_BASEDIR="$PWD"
  SAN="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
  cmake -S . -B build-san -DCMAKE_BUILD_TYPE=Sanitize -DCMAKE_CXX_COMPILER=clang++ -DSTAPLESIM_FUZZ=ON \
    -DSTAPLESIM_BUILD_TESTS=OFF "-DCMAKE_CXX_FLAGS=-O1 -gline-tables-only $SAN -fsanitize=fuzzer-no-link" >/dev/null
  cmake --build build-san -j2 --target fuzz_scene fuzz_trajectory fuzz_ndjson fuzz_mesh fuzz_session
fi
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
mkdir -p build-san/fuzz-artifacts
run_one() {
  local t=$1 max_len=16384 quiet=()
  [ "$t" = session ] && max_len=65536
  [ "$t" = ndjson ] && quiet=(-close_fd_mask=2)  # its malformed-line reports, not libFuzzer's stats
  mkdir -p "build-san/fuzz-work/$t"
  local runs=()
  if [ -z "$explore" ]; then
    case $t in scene) runs=(-runs=150000) ;; trajectory) runs=(-runs=50000) ;; ndjson) runs=(-runs=100000) ;;
      session) runs=(-runs=10000) ;; mesh) runs=(-runs=400) ;; esac
    runs+=(-seed="$seed")
  fi
  rm -rf "build-san/fuzz-work/$t" && mkdir -p "build-san/fuzz-work/$t"
  if ! "build-san/tests/fuzz/fuzz_$t" "${runs[@]}" ${quiet[@]+"${quiet[@]}"} -max_total_time="$seconds" -max_len=$max_len -timeout=10 -rss_limit_mb=1024 \
      -print_final_stats=1 -artifact_prefix="build-san/fuzz-artifacts/$t-" \
      "build-san/fuzz-work/$t" "tests/fuzz/corpus/$t" >"build-san/fuzz-$t.log" 2>&1; then
    echo "30-fuzz: fuzz_$t FAILED (build-san/fuzz-$t.log):" >&2
    tail -40 "build-san/fuzz-$t.log" >&2
    return 1
  fi
  echo "30-fuzz: fuzz_$t clean: $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "build-san/fuzz-$t.log" | grep -o '[0-9]*$') runs (time cap ${seconds} s)" >&2
}
export -f run_one
export seconds seed explore
printf '%s\n' scene trajectory ndjson mesh session | xargs -P 2 -I{} bash -c 'run_one {}'
echo "30-fuzz: stage $(( $(date +%s) - start )) s" >&2
