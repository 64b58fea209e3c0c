#!/usr/bin/env bash
# Builds the libFuzzer targets of test/fuzz/ (clang-14, -fsanitize=fuzzer,address,undefined) in
# build-fuzz/ and runs each for a bounded time on its seed corpus (test/fuzz/corpus/<target>/).
#   bash tools/fuzz.sh [SECONDS_PER_TARGET]      (default 60)
# Environment: FUZZ_TARGETS="fuzz_config fuzz_times" runs only those; FUZZ_JOBS=2 runs two
# targets at a time (one core each); FUZZ_BUILD_DIR (default build-fuzz).
# Inputs that grew the coverage go to build-fuzz/corpus/<target>/ (the seed folders stay as
# committed); crashes, timeouts, leaks and out-of-memory inputs to build-fuzz/artifacts/<target>/.
# Prints executions and findings per target; exits non-zero when any target found something.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
build="${FUZZ_BUILD_DIR:-build-fuzz}"
jobs="${FUZZ_JOBS:-1}"
root="$PWD"

# clang and the libFuzzer / sanitizer runtimes (tools/setup.sh installs them too).
if ! command -v clang++-14 >/dev/null || ! dpkg-query -W -f='${Status}' libclang-rt-14-dev 2>/dev/null | grep -q "install ok installed"; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq clang-14 libclang-rt-14-dev >&2
fi

start=$(date +%s)
mkdir -p "$build"
CC=clang-14 CXX=clang++-14 cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLOOPDETECT_FUZZ=ON \
  -DLOOPDETECT_BUILD_TESTS=OFF -DLOOPDETECT_BUILD_TOOLS=OFF >"$build/configure.log" 2>&1 || {
  cat "$build/configure.log" >&2
  exit 1
}
cmake --build "$build" -j2 --target fuzz_targets >&2
echo "fuzz: built in $(($(date +%s) - start)) s" >&2

# Longest input per target: a little above its largest seed.
max_len() {
  case "$1" in
    fuzz_vocabulary_ldv | fuzz_vocabulary_dbow2 | fuzz_checkpoint) echo 16384 ;;
    fuzz_vocabulary_orbvoc | fuzz_database) echo 8192 ;;
    *) echo 4096 ;;
  esac
}

targets=()
if [ -n "${FUZZ_TARGETS:-}" ]; then
  read -r -a targets <<<"$FUZZ_TARGETS"
else
  for source in test/fuzz/fuzz_*.cc; do targets+=("$(basename "$source" .cc)"); done
fi

run_target() {
  local name="$1"
  local corpus="$build/corpus/$name" artifacts="$build/artifacts/$name"
  rm -rf "$artifacts"
  mkdir -p "$corpus" "$artifacts"
  local rc=0
  # -rss_limit_mb also caps single allocations (-malloc_limit_mb defaults to it): a size field
  # trusted before it is checked against the file shows up as an out-of-memory finding.
  # intercept_tls_get_addr=0: see tools/sanitize.sh (the runtime's TLS heuristic kills LSan's tracer).
  ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:intercept_tls_get_addr=0}" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
    "$build/fuzz/$name" "$corpus" "test/fuzz/corpus/$name" -max_total_time="$seconds" -max_len="$(max_len "$name")" \
    -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 -artifact_prefix="$artifacts/" \
    >"$build/$name.log" 2>&1 || rc=$?
  local execs findings
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$build/$name.log" | tail -1)
  findings=$(find "$artifacts" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \) | wc -l)
  if [ "$rc" -ne 0 ] && [ "$findings" -eq 0 ]; then findings=1; fi  # died without an artifact
  printf '%-32s %10s executions  %d findings  (exit %d, corpus %d files)\n' "$name" "${execs:-?}" "$findings" "$rc" \
    "$(find "$corpus" -type f | wc -l)" >"$build/$name.summary"
}

running=0
for name in "${targets[@]}"; do
  if [ ! -x "$build/fuzz/$name" ]; then
    echo "fuzz: no target $name" >&2
    exit 2
  fi
  run_target "$name" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait || true

total_findings=0
echo "fuzz: ${seconds} s per target, $(date -u +%FT%TZ)"
for name in "${targets[@]}"; do
  cat "$build/$name.summary"
  count=$(awk '{print $4}' "$build/$name.summary")
  if [ "$count" != "0" ]; then
    total_findings=$((total_findings + count))
    echo "---- $name: $build/$name.log (last lines); inputs in $build/artifacts/$name/" >&2
    grep -E "ERROR|SUMMARY|runtime error|Test unit written|deadly signal|out-of-memory|timeout" "$build/$name.log" | head -20 >&2 || true
  fi
done
echo "fuzz: ${#targets[@]} targets, $total_findings findings, $(($(date +%s) - start)) s in all"
[ "$total_findings" -eq 0 ]
