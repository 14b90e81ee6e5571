#!/usr/bin/env bash
# Test hosts for the MPI build, made the way a small cluster looks (README "Running on a cluster
# with MPI"): N Linux network namespaces, each a "host" with its own network stack and its own
# hostname (a UTS namespace per launch), joined by veth pairs to a bridge that lives in a
# namespace of its own. Every address is in 10.77.21.0/24 and exists only inside these
# namespaces; nothing is added to, or changed on, the machine's own interfaces.
#
#   bash tests/mpi/hosts.sh [--hosts N] [--slurm] [--deadline S] -- COMMAND [ARGS...]
#
# makes the hosts node-a, node-b, ... (N from 2 to 8, default 3), runs COMMAND in the root
# namespace with these in its environment, and removes every namespace it made when COMMAND ends,
# fails, times out (S seconds, default 240: COMMAND is killed and the exit is 124) or this script
# is interrupted:
#
#   TUNER_HOSTS_MPIRUN  a launcher: "$TUNER_HOSTS_MPIRUN -np 3 prog args" runs mpirun on node-a
#                       with the hostfile below, an rsh agent that starts the remote daemons
#                       through `ip netns exec`, TCP only (--mca btl tcp,self, the OOB over TCP),
#                       and only on 10.77.21.0/24
#   TUNER_HOSTS_FILE    the hostfile (one slot per host)
#   TUNER_HOSTS         "node-a=NS node-b=NS ...": each host's namespace (for `ip netns pids`)
#   TUNER_HOSTS_ON      "$TUNER_HOSTS_ON node-b CMD..." runs CMD on that host
#
# --slurm also starts a Slurm cluster of these hosts from Debian's packages (slurm-wlm, munge):
# munged with a key of its own, slurmctld on node-a and slurmd on every host, all configured in
# the temporary folder (nothing in /etc is read or changed but Slurm's own plugstack.conf), and
# sets SLURM_CONF and TUNER_HOSTS_SLURM=1. Without those packages it says so and sets neither.
#
# Exit 77 (ctest's SKIP_RETURN_CODE) with one line on stderr where namespaces cannot be made
# (not root, no `ip netns`, no `unshare --uts`, no mpirun).
set -euo pipefail

hosts=3
deadline=240
slurm=0
while [ $# -gt 0 ]; do
  case "$1" in
    --hosts) hosts="$2"; shift 2 ;;
    --slurm) slurm=1; shift ;;
    --deadline) deadline="$2"; shift 2 ;;
    --) shift; break ;;
    *) echo "hosts.sh: unknown option $1 (usage: hosts.sh [--hosts N] [--deadline S] -- COMMAND...)" >&2; exit 2 ;;
  esac
done
if [ $# -eq 0 ] || ! [[ "$hosts" =~ ^[2-8]$ ]] || ! [[ "$deadline" =~ ^[0-9]+$ ]]; then
  echo "hosts.sh: usage: hosts.sh [--hosts 2..8] [--slurm] [--deadline S] -- COMMAND [ARGS...]" >&2
  exit 2
fi

skip() { echo "mpi-hosts: skipped: $*" >&2; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "making network namespaces needs root (uid $(id -u))"
command -v ip >/dev/null || skip "no ip command (iproute2)"
command -v unshare >/dev/null || skip "no unshare command (util-linux)"
command -v mpirun >/dev/null || skip "no mpirun (openmpi-bin)"

# Names carry this script's pid, so concurrent runs (other worktrees) never meet; namespaces left
# by a run that was killed outright (SIGKILL leaves no trap) are removed once their owner is gone.
prefix="tph$$"
for ns in $(ip netns list 2>/dev/null | awk '{print $1}' | grep -E '^tph[0-9]+[a-z]$' || true); do
  owner="${ns#tph}"; owner="${owner%?}"
  if ! kill -0 "$owner" 2>/dev/null; then
    for pid in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$pid" 2>/dev/null || true; done
    ip netns del "$ns" 2>/dev/null || true
  fi
done

names=(node-a node-b node-c node-d node-e node-f node-g node-h)
names=("${names[@]:0:$hosts}")
work="$(mktemp -d /tmp/tuner-hosts.XXXXXX)"
made=()
child=""

cleanup() {
  local rc=$?
  trap - EXIT INT TERM HUP
  if [ -n "${child:-}" ] && kill -0 "$child" 2>/dev/null; then
    kill -TERM "$child" 2>/dev/null || true
    sleep 1
    kill -KILL "$child" 2>/dev/null || true
  fi
  # Kill whatever still runs on the hosts (a hung rank, an orted), then remove the namespaces:
  # their veth ends and the bridge go with them.
  for ns in "${made[@]}"; do
    for pid in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$pid" 2>/dev/null || true; done
  done
  for ns in "${made[@]}"; do ip netns del "$ns" 2>/dev/null || true; done
  if [ -f "$work/munge/pid" ]; then kill -9 "$(cat "$work/munge/pid")" 2>/dev/null || true; fi
  rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

make_ns() {
  ip netns add "$1" 2>/dev/null || skip "cannot create network namespace $1 ($(ip netns add "$1" 2>&1 | head -1))"
  made+=("$1")
  ip -n "$1" link set lo up
}

# The switch: a bridge in its own namespace.
make_ns "${prefix}s"
ip -n "${prefix}s" link add br0 type bridge
ip -n "${prefix}s" link set br0 up
hosts_map=""
i=0
for h in "${names[@]}"; do
  i=$((i + 1))
  ns="${prefix}${h#node-}"
  make_ns "$ns"
  # The veth pair is created inside the host's namespace with its peer in the switch's: neither
  # end ever exists in the machine's own namespace.
  ip -n "$ns" link add eth0 type veth peer name "p$i" netns "${prefix}s"
  ip -n "${prefix}s" link set "p$i" master br0 up
  ip -n "$ns" addr add "10.77.21.$i/24" dev eth0
  ip -n "$ns" link set eth0 up
  hosts_map="$hosts_map $h=$ns"
  echo "$h slots=1" >>"$work/hostfile"
done
hosts_map="${hosts_map# }"
unshare --uts true 2>/dev/null || skip "unshare --uts fails (no UTS namespaces)"

# on HOST CMD...: CMD in HOST's network namespace, in a fresh UTS namespace named HOST.
cat >"$work/on" <<ON
#!/bin/sh
host="\$1"; shift
case " $hosts_map " in
  *" \$host="*) ns="\$(echo " $hosts_map " | sed "s/.* \$host=\\([^ ]*\\) .*/\\1/")" ;;
  *) echo "hosts.sh: no test host \$host" >&2; exit 255 ;;
esac
exec ip netns exec "\$ns" unshare --uts sh -c 'hostname "\$0" && exec "\$@"' "\$host" "\$@"
ON
# The rsh agent mpirun calls as it would call ssh: [options] HOST COMMAND-WORDS...; the words
# are joined and run by a shell on that host, as sshd does.
cat >"$work/agent" <<AGENT
#!/bin/sh
while [ \$# -gt 0 ]; do
  case "\$1" in -*) shift ;; *) break ;; esac
done
host="\$1"; shift
exec "$work/on" "\$host" sh -c "\$*"
AGENT
cat >"$work/mpirun" <<MPIRUN
#!/bin/sh
exec "$work/on" node-a mpirun --allow-run-as-root --hostfile "$work/hostfile" \\
    --mca plm_rsh_agent "$work/agent" \\
    --mca btl tcp,self --mca btl_tcp_if_include 10.77.21.0/24 \\
    --mca oob tcp --mca oob_tcp_if_include 10.77.21.0/24 \\
    "\$@"
MPIRUN
chmod +x "$work/on" "$work/agent" "$work/mpirun"

start_slurm() {
  for p in munged slurmctld slurmd sbatch nsenter; do
    if ! command -v "$p" >/dev/null; then
      echo "hosts.sh: no $p (slurm-wlm, munge): no Slurm, its test skips" >&2
      return 0
    fi
  done
  # munged insists that every folder above its socket is searchable by all.
  chmod 711 "$work"
  mkdir -m 755 "$work/munge" "$work/slurm"
  head -c 1024 /dev/urandom >"$work/munge/key"
  chmod 400 "$work/munge/key"
  munged --key-file="$work/munge/key" --socket="$work/munge/socket" --pid-file="$work/munge/pid" \
    --log-file="$work/munge/log" --seed-file="$work/munge/seed"
  local nodes="" i=0
  for h in "${names[@]}"; do
    i=$((i + 1))
    nodes="$nodes
NodeName=$h NodeAddr=10.77.21.$i CPUs=1 State=UNKNOWN"
  done
  cat >"$work/slurm/slurm.conf" <<CONF
ClusterName=tunerhosts
SlurmctldHost=node-a(10.77.21.1)
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/slurm/state
SlurmdSpoolDir=$work/slurm/spool-%n
SlurmctldPidFile=$work/slurm/slurmctld.pid
SlurmdPidFile=$work/slurm/slurmd-%n.pid
SlurmctldLogFile=$work/slurm/slurmctld.log
SlurmdLogFile=$work/slurm/slurmd-%n.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
MpiDefault=none
SwitchType=switch/none
$nodes
PartitionName=hosts Nodes=$(IFS=,; echo "${names[*]}") Default=YES MaxTime=INFINITE State=UP
CONF
  mkdir -p "$work/slurm/state"
  export SLURM_CONF="$work/slurm/slurm.conf"
  # The daemons enter a host's network namespace with nsenter rather than `ip netns exec`, which
  # would mount a sysfs of its own without the cgroup mounts that slurmd checks for.
  local ns
  ns="$(host_ns node-a)"
  nsenter --net="/run/netns/$ns" unshare --uts sh -c 'hostname node-a && exec slurmctld -i'
  for h in "${names[@]}"; do
    ns="$(host_ns "$h")"
    nsenter --net="/run/netns/$ns" unshare --uts sh -c "hostname $h && exec slurmd"
  done
  local t=0
  until [ "$("$work/on" node-a sinfo -h -o %T 2>/dev/null | sort -u)" = idle ]; do
    t=$((t + 1))
    if [ "$t" -gt 100 ]; then
      echo "hosts.sh: the Slurm nodes did not come up within 20 s (logs: $work/slurm); no Slurm" >&2
      return 0
    fi
    sleep 0.2
  done
  export TUNER_HOSTS_SLURM=1
}
host_ns() { echo "${prefix}${1#node-}"; }
if [ "$slurm" -eq 1 ]; then start_slurm; fi

export TUNER_HOSTS_MPIRUN="$work/mpirun" TUNER_HOSTS_FILE="$work/hostfile" \
  TUNER_HOSTS="$hosts_map" TUNER_HOSTS_ON="$work/on"
set +e
timeout --kill-after=5 "$deadline" "$@" &
child=$!
wait "$child"
rc=$?
set -e
if [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then
  echo "hosts.sh: $1 did not finish within $deadline s; killed" >&2
fi
exit "$rc"
