#!/usr/bin/env bash
# The test suite under sanitizers, each in its own build folder:
#
#   bash scripts/sanitize.sh asan   # build-asan (clang): AddressSanitizer + UndefinedBehavior-
#                                   # Sanitizer (+ LeakSanitizer where it works), the ctest suite
#   bash scripts/sanitize.sh tsan   # build-tsan (clang): ThreadSanitizer, the tests that run threads
#   bash scripts/sanitize.sh all    # both (the default; what .ci/run does)
#
# Every report is fatal (halt_on_error, -fno-sanitize-recover), so a finding fails its test and
# the script exits non-zero. The test programs start the sanitized simulate/tuner/compare, which
# inherit the same options: a report in a child shows up as its exit code and on its stderr.
#
# Left out of the sanitizer passes (they run in the normal build): the pure-Python model reference
# check (label "reference": hundreds of simulate runs, it tests numbers, not memory) and the
# headless-browser dashboard test (Chromium, minutes under a sanitizer).
#
# The GoogleTest binaries run as shards (run_shards below): each of unit_tests and e2e_tests as
# $(nproc) processes at once, each running its share of the tests (GTEST_TOTAL_SHARDS), instead of
# ctest's one process per test; an ASan binary takes about 0.3 s of CPU to start, 600 times. The
# tests are written to run side by side (ctest -j runs them so in every build). A test that fails
# or crashes fails its shard and the pass; the shards' test counts must add up to what the filter
# lists, so no test is silently lost. SANITIZE_CTEST_ARGS runs ctest instead, one process per
# test, with those extra arguments, e.g. SANITIZE_CTEST_ARGS="-R CliSignals" (a crash then takes
# down only its own test, and ctest's per-test timeout applies).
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

# run_shards DIR LIMIT FILTER: the tests of DIR's GoogleTest binaries (bin/unit_tests,
# bin/e2e_tests) that match the GoogleTest FILTER, each binary split into $shards shards
# (GoogleTest deals the tests out by their index), run from DIR/tests (ctest's working directory
# for them) by a pool of $pool processes at a time, the sanitizer's environment inherited; LIMIT
# seconds for each shard. More shards than processes, so that a shard that holds the slow tests
# does not leave the other cores idle at the end. Then any other ctest test of DIR that is not
# excluded (none today).
run_shards() {
  local dir limit="$2" filter="$3" bin i rc failed=0 expected=0 ran=0 n k shards pool log
  shards=$((4 * jobs))
  pool="$jobs"
  local tasks=()
  rm -f "$1"/shard-*.log "$1"/shard-*.log.rc
  dir="$(cd "$1" && pwd)"
  for bin in "$dir/bin/unit_tests" "$dir/bin/e2e_tests"; do
    [ -x "$bin" ] || continue
    n=$("$bin" --gtest_list_tests --gtest_filter="$filter" | grep -c '^  ' || true)
    expected=$((expected + n))
    for ((i = 0; i < shards; ++i)); do tasks+=("$bin $i"); done
  done
  # One line per shard, "BINARY INDEX"; each writes DIR/shard-NAME-INDEX.log and its exit code
  # to .rc beside it.
  printf '%s\n' "${tasks[@]}" |
    SHARD_DIR="$dir" SHARD_TOTAL="$shards" SHARD_LIMIT="$limit" SHARD_FILTER="$filter" \
    xargs -P "$pool" -L 1 bash -c '
      log="$SHARD_DIR/shard-$(basename "$1")-$2.log"
      rc=0
      (cd "$SHARD_DIR/tests" && GTEST_TOTAL_SHARDS="$SHARD_TOTAL" GTEST_SHARD_INDEX="$2" \
        exec timeout --kill-after=20 "$SHARD_LIMIT" "$1" --gtest_filter="$SHARD_FILTER") >"$log" 2>&1 || rc=$?
      echo "$rc" >"$log.rc"' _ || true
  for i in "${!tasks[@]}"; do
    bin="${tasks[$i]% *}"
    log="$dir/shard-$(basename "$bin")-${tasks[$i]##* }.log"
    rc="$(cat "$log.rc" 2>/dev/null || echo "not run")"
    k=$(sed -n 's/^\[==========\] \([0-9]*\) tests\? from .* ran\..*/\1/p' "$log" 2>/dev/null | tail -1)
    ran=$((ran + ${k:-0}))
    if [ "$rc" != 0 ]; then
      failed=1
      echo "sanitize: $log failed (exit $rc$([ "$rc" = 124 ] && echo ": time limit ${limit} s")); its output:" >&2
      grep -v '^\[ \(RUN\|      OK\) ' "$log" | tail -200 >&2 || true
    fi
  done
  [ "$failed" -eq 0 ] || return 1
  if [ "$expected" -eq 0 ] || [ "$ran" -ne "$expected" ]; then
    echo "sanitize: the shards ran $ran tests, the filter lists $expected" >&2
    return 1
  fi
  echo "sanitize: $dir: $ran tests passed in ${#tasks[@]} shards, $pool at a time"
  ctest --test-dir "$dir" --output-on-failure --no-tests=ignore -j"$jobs" --timeout 900 \
    -E "$exclude_tests" -LE 'reference|unit|e2e'
}

# The end-to-end tests bound every wait for a child program (tests/e2e_support.hpp: 120 s for a
# run, 60 s for a signalled program to stop, the serve harness's polls). Under a sanitizer the
# same run is several times slower, more on a loaded machine, and a bound that expires kills a
# program that was only slow (exit 137: seen under ASan with another build running). The harness
# multiplies its bounds by TUNER_TEST_TIMEOUT_SCALE; the per-test ctest --timeout below stays the
# last resort. Measured on an idle 2-core machine, the slowest e2e test takes 9 s under ASan.
asan_timeout_scale="${TUNER_TEST_TIMEOUT_SCALE:-4}"
tsan_timeout_scale="${TUNER_TEST_TIMEOUT_SCALE:-6}"

configure_and_build() {  # folder, C++ compiler, TUNER_SANITIZE, extra flags, [more cmake arguments]
  local dir="$1" cxx="$2" sanitizers="$3" flags="$4"
  shift 4
  echo "sanitize: configuring $dir ($cxx, TUNER_SANITIZE=$sanitizers${*:+ $*})"
  # A folder configured with another compiler is configured anew (CMake cannot switch in place).
  if [ -f "$dir/CMakeCache.txt" ] &&
     ! grep -qx "CMAKE_CXX_COMPILER:[A-Z]*=$cxx" "$dir/CMakeCache.txt"; then
    rm -rf "$dir/CMakeCache.txt" "$dir/CMakeFiles"
  fi
  # -DTUNER_TEST_OPT=-O0: the test sources themselves unoptimised (tests/CMakeLists.txt): under
  # clang's ASan + UBSan that compiles tests/e2e_cli.cpp in 12.8 s of CPU against 31.3 s at -O2,
  # while the project's code, what the sanitizers are there for, keeps -O2.
  # -g1: line tables, enough for the reports' stack traces (file:line), and a third less compile
  # time than -g (measured on tests/test_tuning.cpp under GCC's ASan: 33 s against 45 s of CPU).
  cmake -S . -B "$dir" -DCMAKE_CXX_COMPILER="$cxx" \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
    -DTUNER_SANITIZE="$sanitizers" -DCMAKE_CXX_FLAGS="$flags" -DTUNER_TEST_OPT=-O0 "$@" \
    -DTUNER_BUILD_BENCHMARKS=OFF -DTUNER_BUILD_TESTS=ON >"$dir.configure.log" 2>&1 ||
    { cat "$dir.configure.log" >&2; return 1; }
  echo "sanitize: building $dir"
  local TIMEFORMAT="sanitize: $dir built in %0R s (CPU %0U s user + %0S s sys)"
  # build_targets (set by the caller): only what its tests run; empty: everything.
  time cmake --build "$dir" -j"$jobs" ${build_targets[@]:+--target "${build_targets[@]}"} \
    >"$dir.build.log" 2>&1 || { tail -60 "$dir.build.log" >&2; return 1; }
}

find_clang() {  # prints the path of clang++ (Debian 12: clang-14)
  local c
  for c in clang++ clang++-14; do
    if command -v "$c" >/dev/null 2>&1; then command -v "$c"; return 0; fi
  done
  echo "sanitize: clang++ not found (bash scripts/setup.sh installs clang and libclang-rt-14-dev)" >&2
  return 1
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
  # clang, not GCC: the same ASan + UBSan build compiles 2.5x faster with clang 14 than with
  # GCC 12 (tests/test_tuning.cpp: 17 s against 41 s of CPU; GCC's UBSan alone takes 42 s), and
  # clang's -fsanitize=undefined has the checks GCC's leaves out (float-cast-overflow) or that
  # were left out here under GCC for speed (pointer-overflow, alignment, null). GCC stays the
  # compiler of the normal build.
  # The batched SIMD kernel (core/batch_kernel.cpp: its generic, AVX2 and AVX-512 objects;
  # core/CMakeLists.txt, TUNER_KERNEL_NO_SANITIZE) is compiled without ASan and UBSan. Under ASan
  # each of its vector loads and stores is a library call (__asan_loadN/storeN): the pass spent
  # most of its time in it (one bit-identity test took 536 s). With UBSan alone clang still needed
  # over 8.5 minutes of CPU for one of the three objects (it was stopped there), against 8.8 s with
  # neither; six such objects (here and in the fuzz build) were most of CI's time. The same
  # template instantiated for one lane (core/simulator.cpp: rollout, simulate, the scalar
  # reference the batched kernel is checked against bit for bit, on every controller) and all
  # the rest of the project keep ASan and UBSan.
  # Without the AVX-512 kernel object (TUNER_AVX512_KERNEL=OFF; the AVX2 one is then what runs):
  # built by clang 14 it does not give the scalar path's bits (BatchRollout.* failed here: itae,
  # settling_time and peak_u differ in the last bits on every controller, avx512 only; the generic
  # and AVX2 objects match). GCC's AVX-512 object, the normal build's, matches and is tested there.
  # The same folder builds the libFuzzer targets (TUNER_FUZZ=ON: the project's libraries also get
  # libFuzzer's coverage instrumentation, -fsanitize=fuzzer-no-link, which the kernel objects are
  # left without as well), so .ci/run's fuzz pass (FUZZ_BUILD_DIR=build-asan scripts/fuzz.sh)
  # compiles nothing again: one ASan + UBSan build of the project instead of two.
  local cxx
  cxx="$(find_clang)"
  configure_and_build build-asan "$cxx" "address,undefined" "-fno-sanitize-recover=all" \
    -DTUNER_KERNEL_NO_SANITIZE=address,undefined,fuzzer-no-link -DTUNER_AVX512_KERNEL=OFF \
    -DTUNER_FUZZ=ON
  local leaks=0
  if lsan_works; then leaks=1; else echo "sanitize: LeakSanitizer does not work here; detect_leaks=0"; fi
  export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=$leaks:detect_stack_use_after_return=1:strict_string_checks=1:check_initialization_order=1:symbolize=1"
  export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:symbolize=1"
  export TUNER_TEST_TIMEOUT_SCALE="$asan_timeout_scale"
  echo "sanitize: build-asan: running the test suite (ASAN_OPTIONS=$ASAN_OPTIONS, TUNER_TEST_TIMEOUT_SCALE=$TUNER_TEST_TIMEOUT_SCALE)"
  local TIMEFORMAT="sanitize: build-asan tests ran in %0R s (CPU %0U s user + %0S s sys)"
  if [ ${#extra_ctest[@]} -gt 0 ]; then
    time ctest --test-dir build-asan --output-on-failure -j"$jobs" --timeout 900 -E "$exclude_tests" -LE reference \
      "${extra_ctest[@]}"
  else
    time run_shards build-asan 1800 '*'
  fi
  echo "sanitize: asan pass clean in $(elapsed "$t0") s"
}

# Debian's libtbb is not built with -fsanitize=thread, so TSan cannot see the synchronisation by
# which TBB hands a task to a worker, recycles task memory and joins again, and reports accesses on
# either side as races: TBB's own partitioner state, and the project's results written by a worker
# and read after parallel_for. This bridge makes those edges visible, and only those:
#  - libtbb announces spawn/steal hand-offs through Intel's ITT notification API (and the inline
#    code of its headers does too, for spawn, fold and join, when compiled with
#    -DTBB_USE_PROFILING_TOOLS=2). libtbb loads the ITT "collector" named by INTEL_LIBITTNOTIFY64;
#    the bridge is one, turning "releasing"/"acquired" into __tsan_release/__tsan_acquire.
#  - preloaded, it wraps libtbb's task allocator (r1::allocate/deallocate: a block freed by one
#    thread and reused by another) and the joins (r1::execute_and_wait, r1::wait: the waiter's
#    load-acquire of wait_context::m_ref_count, 8 bytes into the object in oneTBB 2021, happens
#    inside libtbb).
# These are edges TBB really provides (an instrumented libtbb would show TSan the same), so a race
# in project code is still reported. Checked (throwaway programs and edits, not kept): an
# unguarded counter in a parallel_for body, a global written from two threads' parallel_for
# bodies, and a static counter put into CostEngine's parallel_for body (CostEngine.* then fails
# with TSan's exit 66); and without the bridge, CostEngine.* alone gets dozens of false reports.
# Every way the bridge can stop working (another oneTBB ABI, the collector not loaded) brings those
# false reports back, so it fails loudly, never quietly.
write_itt_bridge() {
  cat >"$1.c" <<'C'
/* ITT -> ThreadSanitizer bridge for the sanitizer build (scripts/sanitize.sh); oneTBB 2021 ABI. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>
void __tsan_acquire(void* addr) __attribute__((weak));
void __tsan_release(void* addr) __attribute__((weak));
static void acquire(void* a) { if (__tsan_acquire && a) __tsan_acquire(a); }
static void release(void* a) { if (__tsan_release && a) __tsan_release(a); }
#define REAL(sym, type) static __typeof__(type) real; if (!real) real = (__typeof__(type))dlsym(RTLD_NEXT, #sym)

/* A library exporting __itt_api_version is a "version 1" collector: ITT's static part (inside
   libtbb) then looks each API function up by name, for the groups in INTEL_ITTNOTIFY_GROUPS. */
const char* __itt_api_version(void) { return "pendulum-tuner tsan bridge"; }
void __itt_sync_acquired(void* addr) { acquire(addr); }
void __itt_sync_releasing(void* addr) { release(addr); }
void __itt_sync_prepare(void* addr) { (void)addr; }
void __itt_sync_cancel(void* addr) { (void)addr; }
void __itt_sync_destroy(void* addr) { (void)addr; }

/* tbb::detail::r1::allocate(small_object_pool*&, size_t[, execution_data const&]) */
void* _ZN3tbb6detail2r18allocateERPNS0_2d117small_object_poolEm(void** pool, size_t n) {
  REAL(_ZN3tbb6detail2r18allocateERPNS0_2d117small_object_poolEm, void* (*)(void**, size_t));
  void* p = real(pool, n);
  acquire(p);
  return p;
}
void* _ZN3tbb6detail2r18allocateERPNS0_2d117small_object_poolEmRKNS2_14execution_dataE(void** pool, size_t n, const void* ed) {
  REAL(_ZN3tbb6detail2r18allocateERPNS0_2d117small_object_poolEmRKNS2_14execution_dataE, void* (*)(void**, size_t, const void*));
  void* p = real(pool, n, ed);
  acquire(p);
  return p;
}
/* tbb::detail::r1::deallocate(small_object_pool&, void*, size_t[, execution_data const&]) */
void _ZN3tbb6detail2r110deallocateERNS0_2d117small_object_poolEPvm(void* pool, void* p, size_t n) {
  REAL(_ZN3tbb6detail2r110deallocateERNS0_2d117small_object_poolEPvm, void (*)(void*, void*, size_t));
  release(p);
  real(pool, p, n);
}
void _ZN3tbb6detail2r110deallocateERNS0_2d117small_object_poolEPvmRKNS2_14execution_dataE(void* pool, void* p, size_t n, const void* ed) {
  REAL(_ZN3tbb6detail2r110deallocateERNS0_2d117small_object_poolEPvmRKNS2_14execution_dataE, void (*)(void*, void*, size_t, const void*));
  release(p);
  real(pool, p, n, ed);
}
/* tbb::detail::r1::execute_and_wait(task&, task_group_context&, wait_context&, task_group_context&) */
void _ZN3tbb6detail2r116execute_and_waitERNS0_2d14taskERNS2_18task_group_contextERNS2_12wait_contextES6_(void* t, void* c, void* w, void* wc) {
  REAL(_ZN3tbb6detail2r116execute_and_waitERNS0_2d14taskERNS2_18task_group_contextERNS2_12wait_contextES6_, void (*)(void*, void*, void*, void*));
  real(t, c, w, wc);
  acquire((char*)w + 8);
}
/* tbb::detail::r1::wait(wait_context&, task_group_context&) */
void _ZN3tbb6detail2r14waitERNS0_2d112wait_contextERNS2_18task_group_contextE(void* w, void* c) {
  REAL(_ZN3tbb6detail2r14waitERNS0_2d112wait_contextERNS2_18task_group_contextE, void (*)(void*, void*));
  real(w, c);
  acquire((char*)w + 8);
}
C
  cc -O2 -Wall -shared -fPIC "$1.c" -o "$1.so" -ldl
}

run_tsan() {
  local t0
  t0=$(date +%s)
  # The batched SIMD kernel objects are compiled without TSan (TUNER_KERNEL_NO_SANITIZE): they
  # run no threads and touch only the rollout group's own buffers, which the instrumented engine
  # (core/cost_engine.cpp) hands out and collects. Only the two test binaries and the programs the
  # end-to-end tests run are built. Clang, as for ASan: GCC 12's TSan build of the same targets
  # took 1071 s of CPU from a fresh clone (README "Sanitizers and fuzzing" has clang's), and the
  # ITT bridge below works with either runtime (checked with clang 14: a clean parallel_for
  # passes, a racy body is reported). Without the AVX-512 kernel object, as in the ASan pass
  # (clang 14's is not bit-identical to the scalar path).
  # The tests that run work on several threads: the TBB cost engine, tuning and the optimisers'
  # thread-count determinism (unit), and the programs with --threads, the compare suite runner
  # (a TBB arena of runs), the signal-driven cancel flag, and the tuning service (end to end),
  # with its store-failure retry and multiplexed event stream (ServeStore: all but the paging
  # test, which parses 16 MB of JSON and takes a minute under TSan for no thread it adds).
  local suites='CostEngine|BatchCostEngine|EarlyStop|Tuning|OptDeterminism|OptBudget|OptTwoStage|OptNlopt|CliCompare|CliSignals|CliTuner|CliReproduce|Serve|ServeLoad'
  local threaded="^((${suites})\.|ServeStore\.(AStoreFailure|AnEndTheStore|OneEventStream))"
  # Only the test files that define those suites are built (TUNER_TEST_SOURCES,
  # tests/CMakeLists.txt): the rest would be compiled under TSan for no test that runs.
  local sources
  sources="$(grep -lE "^(TEST|TEST_F|TEST_P)\((${suites}|ServeStore)," tests/test_*.cpp tests/e2e_*.cpp |
    xargs -n1 basename | paste -sd';')"
  local build_targets=(unit_tests e2e_tests)
  configure_and_build build-tsan "$(find_clang)" thread "-DTBB_USE_PROFILING_TOOLS=2" \
    -DTUNER_KERNEL_NO_SANITIZE=thread -DTUNER_AVX512_KERNEL=OFF "-DTUNER_TEST_SOURCES=$sources"
  write_itt_bridge "$root/build-tsan/tsan_itt_bridge"
  if ! grep -q "TBB_VERSION_MAJOR 2021" /usr/include/oneapi/tbb/version.h 2>/dev/null; then
    echo "sanitize: warning: the ITT bridge was written for oneTBB 2021; check its wrappers" >&2
  fi
  export LD_PRELOAD="$root/build-tsan/tsan_itt_bridge.so${LD_PRELOAD:+:$LD_PRELOAD}"
  export INTEL_LIBITTNOTIFY64="$root/build-tsan/tsan_itt_bridge.so" INTEL_ITTNOTIFY_GROUPS=sync
  # Suppressions: see tests/tsan.supp (uninstrumented third-party code only).
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:history_size=4:suppressions=$root/tests/tsan.supp"
  export TUNER_TEST_TIMEOUT_SCALE="$tsan_timeout_scale"
  echo "sanitize: build-tsan: running the threaded tests (TSAN_OPTIONS=$TSAN_OPTIONS, TUNER_TEST_TIMEOUT_SCALE=$TUNER_TEST_TIMEOUT_SCALE)"
  local TIMEFORMAT="sanitize: build-tsan tests ran in %0R s (CPU %0U s user + %0S s sys)"
  if [ ${#extra_ctest[@]} -gt 0 ]; then
    time ctest --test-dir build-tsan --output-on-failure --no-tests=error -j"$jobs" --timeout 900 -E "$exclude_tests" -R "$threaded" \
      "${extra_ctest[@]}"
  else
    # The same selection as a GoogleTest filter: SUITE.* for each suite, and the three ServeStore
    # tests by the start of their names.
    local filter
    filter="$(echo "$suites" | sed 's/|/.*:/g').*:ServeStore.AStoreFailure*:ServeStore.AnEndTheStore*:ServeStore.OneEventStream*"
    time run_shards build-tsan 1800 "$filter"
  fi
  echo "sanitize: tsan pass clean in $(elapsed "$t0") s"
}

case "$what" in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
esac
