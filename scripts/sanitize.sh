#!/usr/bin/env bash
# The test suite under sanitizers, each in its own build folder:
#
#   bash scripts/sanitize.sh asan   # build-asan: AddressSanitizer + UndefinedBehaviorSanitizer
#                                   # (+ LeakSanitizer where it works), the whole ctest suite
#   bash scripts/sanitize.sh tsan   # build-tsan: ThreadSanitizer, the tests that run threads
#   bash scripts/sanitize.sh all    # both (the default; what .ci/run does)
#
# Every report is fatal (halt_on_error, -fno-sanitize-recover), so a finding fails its test and
# the script exits non-zero. The test programs start the sanitized simulate/tuner/compare, which
# inherit the same options: a report in a child shows up as its exit code and on its stderr.
#
# Left out of the sanitizer passes (they run in the normal build): the pure-Python SPEC reference
# check (label "reference": hundreds of simulate runs, it tests numbers, not memory) and the
# headless-browser dashboard test (Chromium, minutes under a sanitizer). Extra ctest arguments can
# be given in SANITIZE_CTEST_ARGS, e.g. SANITIZE_CTEST_ARGS="-R CliSignals".
set -euo pipefail
cd "$(dirname "$0")/.."

what="${1:-all}"
case "$what" in
  asan | tsan | all) ;;
  *) echo "usage: bash scripts/sanitize.sh [asan|tsan|all]" >&2; exit 2 ;;
esac

jobs="$(nproc)"
root="$(pwd)"
extra_ctest=(${SANITIZE_CTEST_ARGS:-})
exclude_tests='^(spec_reference_crosscheck|serve_dashboard_browser)$'

elapsed() { echo "$(( $(date +%s) - $1 ))"; }

# The end-to-end tests bound every wait for a child program (tests/e2e_support.hpp: 120 s for a
# run, 60 s for a signalled program to stop, the serve harness's polls). Under a sanitizer the
# same run is several times slower, more on a loaded machine, and a bound that expires kills a
# program that was only slow (exit 137: seen under ASan with another build running). The harness
# multiplies its bounds by TUNER_TEST_TIMEOUT_SCALE; the per-test ctest --timeout below stays the
# last resort. Measured on an idle 2-core machine, the slowest e2e test takes 9 s under ASan.
asan_timeout_scale="${TUNER_TEST_TIMEOUT_SCALE:-4}"
tsan_timeout_scale="${TUNER_TEST_TIMEOUT_SCALE:-6}"

configure_and_build() {  # folder, TUNER_SANITIZE, extra flags
  local dir="$1" sanitizers="$2" flags="$3"
  echo "sanitize: configuring $dir (TUNER_SANITIZE=$sanitizers)"
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g -DNDEBUG" \
    -DTUNER_SANITIZE="$sanitizers" -DCMAKE_CXX_FLAGS="$flags" \
    -DTUNER_BUILD_BENCHMARKS=OFF -DTUNER_BUILD_TESTS=ON >"$dir.configure.log" 2>&1 ||
    { cat "$dir.configure.log" >&2; return 1; }
  echo "sanitize: building $dir"
  cmake --build "$dir" -j"$jobs" >"$dir.build.log" 2>&1 || { tail -60 "$dir.build.log" >&2; return 1; }
}

# LeakSanitizer needs ptrace-like thread suspension, which some containers forbid; probe it with
# a program that leaks on purpose, and keep detect_leaks=1 only when the leak is reported.
lsan_works() {
  local tmp
  tmp="$(mktemp -d)"
  printf '#include <cstdlib>\nint main() { void* volatile p = std::malloc(64); p = nullptr; return 0; }\n' >"$tmp/leak.cpp"
  local ok=1
  if c++ -fsanitize=address -g "$tmp/leak.cpp" -o "$tmp/leak" 2>/dev/null &&
     ! ASAN_OPTIONS=detect_leaks=1 "$tmp/leak" 2>"$tmp/out" && grep -q "detected memory leaks" "$tmp/out"; then
    ok=0
  fi
  rm -rf "$tmp"
  return $ok
}

run_asan() {
  local t0
  t0=$(date +%s)
  # float-cast-overflow is UB but not part of GCC's -fsanitize=undefined: added. Left out:
  # pointer-overflow, alignment and null. With GCC 12 they and ASan together make the batched
  # SIMD rollout kernel (core/rollout_kernel.hpp, core/lanes.hpp) ~35x slower than a normal build
  # instead of ~10x (measured: 300 evaluations 1.25 s against 0.33 s; 0.035 s unsanitized), which
  # would put this pass far over its time budget; ASan itself reports any null or wild pointer
  # that is dereferenced, and the fuzz build (clang) keeps all three. TUNER_SANITIZE is a list
  # here: the root CMakeLists puts "-fsanitize=" before it, so the second item becomes its own
  # flag, after -fsanitize=address,undefined (GCC applies -f[no-]sanitize in order).
  configure_and_build build-asan "address,undefined;-fno-sanitize=pointer-overflow,alignment,null" \
    "-fsanitize=float-cast-overflow -fno-sanitize-recover=all"
  local leaks=0
  if lsan_works; then leaks=1; else echo "sanitize: LeakSanitizer does not work here; detect_leaks=0"; fi
  export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=$leaks:detect_stack_use_after_return=1:strict_string_checks=1:check_initialization_order=1:symbolize=1"
  export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:symbolize=1"
  export TUNER_TEST_TIMEOUT_SCALE="$asan_timeout_scale"
  echo "sanitize: build-asan: running the test suite (ASAN_OPTIONS=$ASAN_OPTIONS, TUNER_TEST_TIMEOUT_SCALE=$TUNER_TEST_TIMEOUT_SCALE)"
  ctest --test-dir build-asan --output-on-failure -j"$jobs" --timeout 900 -E "$exclude_tests" -LE reference \
    "${extra_ctest[@]}"
  echo "sanitize: asan pass clean in $(elapsed "$t0") s"
}

run_tsan() {
  local t0
  t0=$(date +%s)
  configure_and_build build-tsan thread ""
  # Suppressions: see tests/tsan.supp (only races inside the uninstrumented Debian libtbb).
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:history_size=4:suppressions=$root/tests/tsan.supp"
  # The tests that run work on several threads: the TBB cost engine, tuning and the optimisers'
  # thread-count determinism (unit), and the programs with --threads, the compare suite runner
  # (a TBB arena of runs) and the signal-driven cancel flag (end to end).
  local threaded='^(CostEngine|BatchCostEngine|Tuning|OptDeterminism|OptBudget|OptTwoStage|OptNlopt|CliCompare|CliSignals|CliTuner|CliReproduce)\.'
  export TUNER_TEST_TIMEOUT_SCALE="$tsan_timeout_scale"
  echo "sanitize: build-tsan: running the threaded tests (TSAN_OPTIONS=$TSAN_OPTIONS, TUNER_TEST_TIMEOUT_SCALE=$TUNER_TEST_TIMEOUT_SCALE)"
  ctest --test-dir build-tsan --output-on-failure -j"$jobs" --timeout 900 -E "$exclude_tests" -R "$threaded" \
    "${extra_ctest[@]}"
  echo "sanitize: tsan pass clean in $(elapsed "$t0") s"
}

case "$what" in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
esac
