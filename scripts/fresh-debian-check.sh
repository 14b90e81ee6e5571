#!/usr/bin/env bash
# Checks README's "Two commands" on a fresh Debian 12: builds a `debootstrap --variant=minbase
# bookworm` system in a folder, clones one commit of this repository into it, and runs command 1
# and command 2 as root inside it, each in its own fresh copy of that system (so each starts
# from nothing, as the README promises). Prints what passed. Not run by CI (it downloads a Debian
# system and every package the project needs; about 15-40 minutes on 2 cores).
#
#   sudo bash scripts/fresh-debian-check.sh /srv/fresh                 # HEAD of this checkout
#   sudo bash scripts/fresh-debian-check.sh /srv/fresh --commit 1a2b3c
#   sudo bash scripts/fresh-debian-check.sh /srv/fresh --only 2        # command 2 only
#   sudo bash scripts/fresh-debian-check.sh /srv/fresh --only ci       # command 1, then .ci/run
#   sudo bash scripts/fresh-debian-check.sh /srv/fresh --base-only     # just debootstrap the base
#
# Into the fresh system goes only what a fresh machine would have plus this machine's CA
# certificates and /root/.npmrc (a proxy or registry mirror, if there is one, works there too):
# no package, no node_modules, no build folder. APT sources are those of a standard Debian 12
# install: bookworm, bookworm-updates and bookworm-security (MIRROR and SECURITY_MIRROR override
# them). The debootstrapped base is kept in FOLDER/base and reused by later runs (delete it, or
# give --new-base, to start from a new one); each command runs in FOLDER/cmdN, made anew from it.
# `--only ci` runs, in a fresh copy of its own (FOLDER/cmdci), command 1 and then `.ci/run` (which
# runs command 2, the comparison gate, MPI, the sanitizers and the fuzzers): CI as it would run on
# a fresh Debian 12 with nothing cached, and the time it takes there. Logs: FOLDER/cmdN.log. Exit 0 when every command run passed, 1 otherwise, 2 bad usage.
#
# "Passed" means: command 1 exits 0 and prints the tuner's result; command 2 exits 0 and ctest
# ran every test, none failed and none was skipped (a skipped test, e.g. the browser test without
# its npm package or Chromium, counts as a failure here, although ctest exits 0 for it).
set -euo pipefail

usage() {
  echo "usage: bash scripts/fresh-debian-check.sh FOLDER [--commit REV] [--only 1|2|ci] [--new-base] [--base-only]" >&2
  exit 2
}

[ $# -ge 1 ] || usage
folder="$1"
shift
commit=HEAD
only=""
new_base=0
base_only=0
while [ $# -gt 0 ]; do
  case "$1" in
    --commit) [ $# -ge 2 ] || usage; commit="$2"; shift 2 ;;
    --only) [ $# -ge 2 ] && [[ "$2" =~ ^([12]|ci)$ ]] || usage; only="$2"; shift 2 ;;
    --new-base) new_base=1; shift ;;
    --base-only) base_only=1; shift ;;
    *) usage ;;
  esac
done

if [ "$(id -u)" -ne 0 ]; then
  echo "fresh-debian-check: run as root (debootstrap, chroot and mounts need it)" >&2
  exit 2
fi
if ! command -v debootstrap >/dev/null 2>&1; then
  echo "fresh-debian-check: debootstrap is missing (apt-get install debootstrap)" >&2
  exit 2
fi

repo="$(cd "$(dirname "$0")/.." && pwd)"
rev="$(git -C "$repo" rev-parse --verify "$commit^{commit}")" || {
  echo "fresh-debian-check: --commit: $commit is not a commit of $repo" >&2
  exit 2
}
mkdir -p "$folder"
folder="$(cd "$folder" && pwd)"
case "$folder" in
  / | /root | /home | /usr | /etc | /var | /tmp) echo "fresh-debian-check: refusing folder $folder" >&2; exit 2 ;;
esac
mirror="${MIRROR:-http://deb.debian.org/debian}"
security_mirror="${SECURITY_MIRROR:-http://deb.debian.org/debian-security}"

# Nothing is ever deleted below a path that has a mount under it (a bound /dev or /sys).
mounted_below() { grep -q " $1/" /proc/self/mounts; }
safe_rm() {
  if mounted_below "$1"; then
    echo "fresh-debian-check: $1 still has mounts; not deleting it" >&2
    exit 1
  fi
  rm -rf --one-file-system "$1"
}

current_root=""
release_root() {  # stop what still runs in the chroot (by pid), then unmount
  local r="$1" p pids=()
  [ -n "$r" ] || return 0
  for p in /proc/[0-9]*; do
    if [ "$(readlink "$p/root" 2>/dev/null)" = "$r" ]; then pids+=("${p#/proc/}"); fi
  done
  if [ ${#pids[@]} -gt 0 ]; then kill -KILL "${pids[@]}" 2>/dev/null || true; sleep 1; fi
  for m in dev/pts dev sys proc; do
    if mountpoint -q "$r/$m"; then umount -R "$r/$m" || umount -R -l "$r/$m" || true; fi
  done
}
trap 'release_root "$current_root"' EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

base="$folder/base"
if [ "$new_base" = 1 ] && [ -d "$base" ]; then safe_rm "$base"; fi
if [ ! -f "$base/.fresh-debian-check-base" ]; then
  [ -d "$base" ] && safe_rm "$base"
  echo "fresh-debian-check: debootstrap --variant=minbase bookworm $base ($mirror)"
  debootstrap --variant=minbase bookworm "$base" "$mirror" >"$folder/debootstrap.log" 2>&1 ||
    { tail -30 "$folder/debootstrap.log" >&2; exit 1; }
  # The sources of a standard Debian 12 install (the installer writes the same three suites).
  rm -f "$base/etc/apt/sources.list"
  cat >"$base/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: $mirror
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: $security_mirror
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  # This machine's CA certificates: the bundle, and the same as a local certificate, so that
  # update-ca-certificates (run when a package pulls in ca-certificates) keeps them.
  mkdir -p "$base/etc/ssl/certs" "$base/usr/local/share/ca-certificates"
  cp /etc/ssl/certs/ca-certificates.crt "$base/etc/ssl/certs/ca-certificates.crt"
  cp /etc/ssl/certs/ca-certificates.crt "$base/usr/local/share/ca-certificates/host-ca-bundle.crt"
  if [ -f /root/.npmrc ]; then install -m 600 /root/.npmrc "$base/root/.npmrc"; fi
  touch "$base/.fresh-debian-check-base"
fi
if [ "$base_only" = 1 ]; then
  echo "fresh-debian-check: base ready in $base (Debian $(cat "$base/etc/debian_version"))"
  exit 0
fi

# The two commands, exactly as README.md's "Two commands" block writes them.
readme_command() {
  git -C "$repo" show "$rev:README.md" |
    awk -v n="$1" '/^## Two commands/ { s = 1 } s && /^```/ { b = !b; next } s && b && prev ~ "^# " n "\\." { print; exit } { prev = $0 }'
}

run_command() {  # N
  local n="$1" root="$folder/cmd$1" log="$folder/cmd$1.log" cmd t0 rc
  if [ "$n" = ci ]; then
    cmd="$(readme_command 1)"
    [ -n "$cmd" ] && cmd="$cmd && bash .ci/run"
  else
    cmd="$(readme_command "$n")"
  fi
  if [ -z "$cmd" ]; then
    echo "fresh-debian-check: README.md at $rev has no command ${n/ci/1} under \"Two commands\"" >&2
    return 1
  fi
  [ -d "$root" ] && safe_rm "$root"
  cp -a "$base" "$root"
  git clone --quiet --no-hardlinks "$repo" "$root/root/pendulum-tuner"
  git -C "$root/root/pendulum-tuner" checkout --quiet --detach "$rev"
  current_root="$root"
  mount -t proc proc "$root/proc"
  mount --rbind /sys "$root/sys" && mount --make-rslave "$root/sys"
  mount --rbind /dev "$root/dev" && mount --make-rslave "$root/dev"
  echo "fresh-debian-check: command $n in $root (log: $log): $cmd"
  t0=$(date +%s)
  set +e
  chroot "$root" /usr/bin/env -i HOME=/root TERM=dumb PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    /bin/bash -c "cd /root/pendulum-tuner && { $cmd; }" >"$log" 2>&1 </dev/null
  rc=$?
  set -e
  echo "fresh-debian-check: command $n exit $rc after $(( $(date +%s) - t0 )) s"
  {
    echo "--- versions in the fresh system"
    chroot "$root" /bin/sh -c 'node --version; npm --version; chromium --version; c++ --version | head -1; cmake --version | head -1' 2>&1
  } >>"$log"
  release_root "$root"
  current_root=""
  return "$rc"
}

declare -A verdict
check_1() {
  local log="$folder/cmd1.log"
  if run_command 1 && grep -q "best cost" "$log"; then
    verdict[1]="PASS: installed, built and tuned ($(grep -m1 "best cost" "$log" | sed 's/^ *//'))"
  else
    verdict[1]="FAIL (see $log)"
  fi
}
check_2() {
  local log="$folder/cmd2.log" rc=0 summary notrun
  run_command 2 || rc=$?
  summary="$(grep -E '^[0-9]+% tests passed' "$log" | tail -1)"
  notrun="$(sed -n '/The following tests did not run/,/^$/p' "$log" | grep -c 'Skipped\|Not Run\|Disabled' || true)"
  if [ "$rc" -eq 0 ] && [ -n "$summary" ] && [ "$notrun" -eq 0 ]; then
    verdict[2]="PASS: $summary, none skipped"
  else
    verdict[2]="FAIL: exit $rc; ${summary:-no ctest summary}; $notrun test(s) did not run (see $log)"
  fi
}

check_ci() {
  local log="$folder/cmdci.log" rc=0
  run_command ci || rc=$?
  if [ "$rc" -eq 0 ] && grep -q "best cost" "$log" && grep -q "^ci: all passes passed" "$log"; then
    verdict[ci]="PASS: command 1 tuned, every pass of .ci/run passed"
  else
    verdict[ci]="FAIL: exit $rc (see $log)"
  fi
}

echo "fresh-debian-check: commit $rev of $repo"
status=0
for n in 1 2 ci; do
  if { [ -z "$only" ] && [ "$n" != ci ]; } || [ "$only" = "$n" ]; then "check_$n"; fi
done
echo
echo "fresh-debian-check: commit $rev, Debian $(cat "$base/etc/debian_version") minbase"
for n in 1 2 ci; do
  if [ -n "${verdict[$n]:-}" ]; then
    echo "  command $n: ${verdict[$n]}"
    case "${verdict[$n]}" in PASS*) ;; *) status=1 ;; esac
  fi
done
if [ -f "$folder/cmd2.log" ] && [ -z "$only" -o "$only" = 2 ]; then
  sed -n '/--- versions in the fresh system/,$p' "$folder/cmd2.log" | sed 's/^/  /'
fi
if [ "$only" = ci ] && [ -f "$folder/cmdci.log" ]; then
  grep '^ci:   ' "$folder/cmdci.log" | sed 's/^/  /' || true
fi
exit "$status"
