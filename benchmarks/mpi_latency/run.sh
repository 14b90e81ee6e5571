#!/usr/bin/env bash
# Checks the README's latency model of a distributed PSO batch ("What a batch costs in MPI"):
# mpi_bench's per-batch time (30 astsmc gain vectors on hardware-robust) against the number of
# ranks N and an emulated one-way link latency L, across test hosts made by tests/mpi/hosts.sh
# (one rank per host, TCP only), for full batches and one-step batches (the messages around almost
# no work); then the model's curves beside the measured points (plot.gp, needs gnuplot).
#
#   bash benchmarks/mpi_latency/run.sh [BUILD_DIR]     # default build-mpi; as root; ~5-10 min
#
# Writes benchmarks/mpi_latency/measured.csv and mpi-latency.png. The kernel here has no netem
# qdisc, so the latency is emulated inside the evaluator (mpi_bench --latency-us L: every message
# is delivered L after it was sent); on a loaded machine sleeping ranks wake late and the points
# scatter upwards. Only N up to the number of cores tests the work term W/N.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="$(cd "${1:-$root/build-mpi}" && pwd)"
bench="$build/bin/mpi_bench"
[ -x "$bench" ] || { echo "run.sh: no $bench (cmake -DWITH_MPI=ON, benchmarks on)" >&2; exit 2; }
ranks="${RANKS:-1 2 3 4}"
latencies="${LATENCIES:-0 30 100 300 1000}"
max_ranks=$(echo $ranks | tr ' ' '\n' | sort -n | tail -1)

sweep="$(mktemp)"
trap 'rm -f "$sweep"' EXIT
cat >"$sweep" <<SWEEP
#!/usr/bin/env bash
set -euo pipefail
echo "mode,ranks,latency_us,batch_us,share_us"
for mode in full one_step; do
  flag=""; [ "\$mode" = one_step ] && flag="--one-step"
  for n in $ranks; do
    for l in $latencies; do
      [ "\$n" = 1 ] && [ "\$l" != 0 ] && continue   # one rank sends no message
      "\$TUNER_HOSTS_MPIRUN" -np "\$n" --bind-to none "$bench" --threads 1 \$flag --latency-us "\$l" \\
          --benchmark_repetitions=5 --benchmark_min_time=0.2 --benchmark_format=json 2>/dev/null |
        python3 -c '
import json, sys
j = json.load(sys.stdin)
med = {b["run_name"].split("/")[0]: b["real_time"] for b in j["benchmarks"]
       if b.get("aggregate_name") == "median"}
print("%s,%s,%s,%.2f,%.2f" % (sys.argv[1], sys.argv[2], sys.argv[3],
      med["BM_DistributedBatch"], med["BM_LocalShare"]))' "\$mode" "\$n" "\$l"
    done
  done
done
SWEEP
chmod +x "$sweep"
hosts=$(( max_ranks < 2 ? 2 : max_ranks ))
load_before="$(cut -d' ' -f1 /proc/loadavg)"
bash "$root/tests/mpi/hosts.sh" --hosts "$hosts" --deadline 3000 -- "$sweep" | tee "$here/measured.csv"
load_after="$(cut -d' ' -f1 /proc/loadavg)"
# The conditions go into the figure's title: on a loaded machine the points mostly measure how
# late the sleeping ranks are woken.
cond="$(nproc) cores, load average $load_before at the start and $load_after at the end"
echo "conditions: $cond" | tee "$here/conditions.txt"
python3 "$here/model.py"
if command -v gnuplot >/dev/null; then
  (cd "$here" && gnuplot -e "cond='$cond'" plot.gp) && echo "figure: $here/mpi-latency.png"
fi
