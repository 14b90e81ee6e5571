#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang, AddressSanitizer and UndefinedBehavior-
# Sanitizer (in build-fuzz/, or a folder given by FUZZ_BUILD_DIR), then runs each for N seconds
# (default 30) from its seed corpus.
#
#   bash scripts/fuzz.sh          # 30 s per target (.ci/run: FUZZ_SEED=1, 60 s per target)
#   bash scripts/fuzz.sh 600      # the longer run, before a release or after touching a parser:
#                                 # 10 minutes per target (about 20 minutes in all)
#   FUZZ_TARGETS=fuzz_cli bash scripts/fuzz.sh 120     # one target only
#   FUZZ_SEED=1 bash scripts/fuzz.sh 60                # libFuzzer's -seed (what .ci/run does)
#
# FUZZ_SEED fixes libFuzzer's random seed, so that a run is repeatable as far as the targets are
# deterministic (from the same corpus; a slower machine just stops earlier in the same sequence);
# without it each run picks its own seed (printed as "Seed:" in the log). .ci/run uses a fixed seed
# so that CI fails on what a change did, not on the luck of a seed; the longer runs by hand, without
# FUZZ_SEED, are the ones that explore.
# Targets: fuzz_scenario (core/scenario.cpp + core/json_reader.cpp, then a rollout of whatever
# parses) and fuzz_cli (the option parsing and flag checks of simulate, tuner and compare).
# The build folder BUILD is build-fuzz, or FUZZ_BUILD_DIR (below; .ci/run: build-asan). New
# interesting inputs go to BUILD/corpus/TARGET (the seeds in tests/fuzz/corpus are only read); a
# crashing input is saved as BUILD/artifacts/TARGET-crash-*, and the script exits 1.
# Reproduce one with: BUILD/bin/TARGET BUILD/artifacts/TARGET-crash-...
# Needs clang and libFuzzer (Debian: clang, libclang-rt-14-dev; scripts/setup.sh installs them).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds="${1:-30}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "usage: bash scripts/fuzz.sh [SECONDS per target, default 30]" >&2
  exit 2
fi
targets=(${FUZZ_TARGETS:-fuzz_scenario fuzz_cli})
seed_flag=()
if [ -n "${FUZZ_SEED:-}" ]; then
  if ! [[ "$FUZZ_SEED" =~ ^[0-9]+$ ]] || [ "$FUZZ_SEED" -lt 1 ]; then
    echo "fuzz: FUZZ_SEED must be a positive integer" >&2
    exit 2
  fi
  seed_flag=(-seed="$FUZZ_SEED")
fi

cxx=""
for c in clang++ clang++-14; do
  if command -v "$c" >/dev/null 2>&1; then cxx="$(command -v "$c")"; break; fi
done
if [ -z "$cxx" ]; then
  echo "fuzz: clang++ not found (bash scripts/setup.sh installs clang and libclang-rt-14-dev)" >&2
  exit 1
fi

# The batched SIMD kernel (core/batch_kernel.cpp, three objects) without ASan, UBSan and coverage
# instrumentation, as in scripts/sanitize.sh: clang took minutes of CPU for each of its sanitized
# objects (over 5 with ASan, over 8.5 with UBSan alone, 9 s with neither), most of this script's
# time, while the targets reach it only through fuzz_cli's tiny tuning runs; its one-lane
# instantiation (core/simulator.cpp, what fuzz_scenario's rollouts run) keeps all three.
# FUZZ_BUILD_DIR: a folder already configured with -DTUNER_FUZZ=ON and the same sanitizers (the
# ASan + UBSan pass's build-asan, which scripts/sanitize.sh configures so: .ci/run builds the
# project once under ASan + UBSan for both passes) is used as it is; any other folder, by default
# build-fuzz, is configured here for the fuzz targets alone.
build="${FUZZ_BUILD_DIR:-build-fuzz}"
if [ -f "$build/CMakeCache.txt" ] && grep -qx 'TUNER_FUZZ:BOOL=ON' "$build/CMakeCache.txt" &&
   grep -qx 'TUNER_SANITIZE:STRING=address,undefined' "$build/CMakeCache.txt"; then
  echo "fuzz: using $build as configured (TUNER_FUZZ=ON, ASan + UBSan)"
else
  cmake -S . -B "$build" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
    -DTUNER_FUZZ=ON -DTUNER_SANITIZE=address,undefined -DCMAKE_CXX_FLAGS="-fno-sanitize-recover=all" \
    -DTUNER_KERNEL_NO_SANITIZE=address,undefined,fuzzer-no-link \
    -DTUNER_BUILD_TESTS=OFF -DTUNER_BUILD_BENCHMARKS=OFF >"$build.configure.log" 2>&1 ||
    { cat "$build.configure.log" >&2; exit 1; }
fi
cmake --build "$build" -j"$(nproc)" --target "${targets[@]}"

# LeakSanitizer needs ptrace-like thread suspension, which some containers forbid (it then aborts
# the whole run with a fatal error): probe it as scripts/sanitize.sh does, with a program that
# leaks on purpose, and keep leak detection (libFuzzer checks for leaks per input too) only when
# that leak is reported.
leaks=0
probe="$(mktemp -d)"
printf '#include <cstdlib>\nint main() { void* volatile p = std::malloc(64); p = nullptr; return 0; }\n' >"$probe/leak.cpp"
if "$cxx" -fsanitize=address -g "$probe/leak.cpp" -o "$probe/leak" 2>/dev/null &&
   ! ASAN_OPTIONS=detect_leaks=1 "$probe/leak" 2>"$probe/out" && grep -q "detected memory leaks" "$probe/out"; then
  leaks=1
else
  echo "fuzz: LeakSanitizer does not work here; detect_leaks=0"
fi
rm -rf "$probe"

# halt on the first report.
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=$leaks:symbolize=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"

mkdir -p "$build/artifacts"

# The targets run at once, each on one core (libFuzzer's default is one process, one thread), as
# many at a time as FUZZ_JOBS (default: the number of cores), so on 2 cores the two targets take
# the time of one. Each still gets its full time and so, on an idle machine, the same number of
# executions as when run alone.
parallel="${FUZZ_JOBS:-$(nproc)}"
if ! [[ "$parallel" =~ ^[0-9]+$ ]] || [ "$parallel" -lt 1 ]; then
  echo "fuzz: FUZZ_JOBS must be a positive integer" >&2
  exit 2
fi
target_setup() {  # sets seeds, dict, max_len for target $1
  case "$1" in
    fuzz_scenario) seeds=tests/fuzz/corpus/scenario; dict=tests/fuzz/scenario.dict; max_len=8192 ;;
    fuzz_cli) seeds=tests/fuzz/corpus/cli; dict=tests/fuzz/cli.dict; max_len=1024 ;;
    *) echo "fuzz: unknown target $1" >&2; exit 2 ;;
  esac
}
for t in "${targets[@]}"; do target_setup "$t"; done  # unknown names fail before any run

run_target() {  # runs target $1; its exit code goes to $build/$1.rc, its seconds to $build/$1.secs
  local t="$1" work="$build/corpus/$1" log="$build/$1.log" start rc
  target_setup "$t"
  mkdir -p "$work"
  rm -f "$build/artifacts/$t-"* "$build/$t.rc" "$build/$t.secs"
  echo "fuzz: $t for ${seconds} s (log: $log)"
  start=$(date +%s)
  # -close_fd_mask=3: the targets' own stdout/stderr (usage messages by the thousand) are dropped;
  # libFuzzer's and the sanitizers' reports still reach the log.
  set +e
  "$build/bin/$t" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2560 -max_len="$max_len" \
    -dict="$dict" -close_fd_mask=3 -print_final_stats=1 -artifact_prefix="$build/artifacts/$t-" \
    -detect_leaks="$leaks" "${seed_flag[@]}" "$work" "$seeds" >"$log" 2>&1
  rc=$?
  set -e
  echo "$rc" >"$build/$t.rc"
  echo "$(($(date +%s) - start))" >"$build/$t.secs"
}

pids=()
for t in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || true; done
  run_target "$t" &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p" || true; done

status=0
for t in "${targets[@]}"; do
  target_setup "$t"
  work="$build/corpus/$t"
  log="$build/$t.log"
  rc=$(cat "$build/$t.rc" 2>/dev/null || echo "?")
  secs=$(cat "$build/$t.secs" 2>/dev/null || echo "?")
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  speed=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  crashes=$(find "$build/artifacts" -name "$t-*" -type f | wc -l)
  corpus=$(find "$work" -type f | wc -l)
  echo "fuzz: $t: ${runs:-?} executions in $secs s (${speed:-?}/s), coverage ${cov:-?} edges," \
       "corpus $corpus new + $(find "$seeds" -type f | wc -l) seeds, $crashes crash file(s), exit $rc"
  if [ "$rc" != 0 ] || [ "$crashes" -ne 0 ]; then
    status=1
    echo "fuzz: $t FAILED; the report:" >&2
    grep -E -A40 'ERROR: |runtime error|deadly signal|Test unit written|==[0-9]+==' "$log" | head -80 >&2 || tail -40 "$log" >&2
  fi
done
exit "$status"
