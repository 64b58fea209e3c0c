#!/usr/bin/env bash
# Sanitizer runs (gcc):
#  1. build-asan/: everything built with -fsanitize=address,undefined (any UB aborts); the whole
#     ctest suite, then `loopdetect bench soak` on a small count, whose exit LeakSanitizer checks.
#  2. build-tsan/: the library and the thread tests with -fsanitize=thread; the tests where
#     threads share a detector, a verifier or a trainer.
#   bash tools/sanitize.sh
# Environment: SANITIZE_ONLY=address|thread runs one of the two; ASAN_CTEST_ARGS adds ctest
# arguments (e.g. "-E Cli" to leave the CLI tests out); TSAN_FILTER replaces the gtest filter of
# the TSan run. Exits non-zero on any sanitizer report or test failure.
set -euo pipefail
cd "$(dirname "$0")/.."
only="${SANITIZE_ONLY:-}"
export LOOPDETECT_NO_PROGRESS=1

# Every report is fatal; LeakSanitizer ignores what the suppressions file lists (third-party
# one-time allocations), nothing of ours.
# intercept_tls_get_addr=0: the __tls_get_addr interceptor of GCC <= 13 / LLVM <= 16 (Debian 12
# has GCC 12) takes a dynamic TLS block that happens to start 16 bytes into a page for a glibc
# 2.19 header and reads a bogus range from the two words before it; LeakSanitizer's tracer then
# dies scanning that range at exit ("Tracer caught signal 11"), with no leak found (README,
# "Reliability"). Off, LeakSanitizer does not scan dynamic TLS blocks: that can only add leak
# reports (fewer roots), never hide one.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1:intercept_tls_get_addr=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$PWD/tools/lsan.supp:print_suppressions=0"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/tools/tsan.supp"

failed=()
step() { echo "sanitize: $* ($(date +%T))" >&2; }
# Runs a build step quietly into a log; shows the log's end when it fails.
quiet() {
  local log="$1"
  shift
  "$@" >"$log" 2>&1 || {
    tail -60 "$log" >&2
    echo "sanitize: failed: $* (log: $log)" >&2
    exit 1
  }
}

if [ -z "$only" ] || [ "$only" = address ]; then
  start=$(date +%s)
  step "ASan + UBSan build in build-asan/"
  mkdir -p build-asan
  quiet build-asan/configure.log cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLOOPDETECT_SANITIZE=address
  quiet build-asan/build.log cmake --build build-asan -j2
  step "ASan + UBSan: ctest (built in $(($(date +%s) - start)) s)"
  # shellcheck disable=SC2086
  ctest --test-dir build-asan --output-on-failure -j2 ${ASAN_CTEST_ARGS:-} || failed+=("ASan + UBSan ctest")
  step "ASan + LeakSanitizer: bench soak, 3000 frames"
  if build-asan/loopdetect bench soak --frames 3000 --report-every 1000 >build-asan/soak.log 2>&1; then
    tail -3 build-asan/soak.log
  else
    cat build-asan/soak.log >&2
    failed+=("ASan + LeakSanitizer soak")
  fi
  step "ASan + UBSan done ($(($(date +%s) - start)) s)"
fi

if [ -z "$only" ] || [ "$only" = thread ]; then
  start=$(date +%s)
  step "TSan build in build-tsan/"
  mkdir -p build-tsan
  quiet build-tsan/configure.log cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLOOPDETECT_SANITIZE=thread \
    -DLOOPDETECT_BUILD_TOOLS=OFF
  quiet build-tsan/build.log cmake --build build-tsan -j2 --target loopdetect_thread_tests
  # The tests where threads share a detector, a verifier or a dataset; the rest are
  # single-threaded (or only use threads inside one call whose results the tests compare; the
  # verification's own threads are covered by ThreadsInsideOneVerification...).
  filter="${TSAN_FILTER:-LoopDetector.ResultsCanBeReadFromAnotherThreadWhileFramesAreAdded:LoopDetectorThreads.*:GeometricVerification.ResultsDoNotDependOnOtherThreads:GeometricVerification.ThreadsInsideOneVerificationDoNotChangeItsResult:VocabularyTraining.ResultDoesNotDependOnTheThreadCount}"
  step "TSan: $filter (built in $(($(date +%s) - start)) s)"
  build-tsan/loopdetect_thread_tests --gtest_filter="$filter" || failed+=("TSan thread tests")
  step "TSan done ($(($(date +%s) - start)) s)"
fi

if [ ${#failed[@]} -gt 0 ]; then
  printf 'sanitize: FAILED: %s\n' "${failed[@]}" >&2
  exit 1
fi
echo "sanitize: clean" >&2
