#!/usr/bin/env bash
# Installs the Debian 12 packages the build, the tests and the reports need. Idempotent, and
# quick when everything is present (no apt-get call at all then). Run as root.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libtbb-dev libspdlog-dev libfmt-dev
  libnlopt-dev libnlopt-cxx-dev libpagmo-dev libcli11-dev nlohmann-json3-dev
  libbenchmark-dev libgtest-dev googletest
  python3 gnuplot-nox
  # the tuning service (`tuner serve`): HTTP, the SQLite job store, and its dashboard's browser test
  libcpp-httplib-dev libsqlite3-dev chromium nodejs
  # the fuzz targets (scripts/fuzz.sh) and the ASan + UBSan pass (scripts/sanitize.sh asan):
  # clang and its sanitizer and libFuzzer runtimes; the TSan pass uses gcc's, which
  # build-essential brings
  clang libclang-rt-14-dev
  # the style checks: .ci/run's clang-format check of every C++ file, and .clang-tidy
  clang-format clang-tidy
  # the optional MPI build (-DWITH_MPI=ON; README "Running on a cluster with MPI"), which CI tests
  libopenmpi-dev openmpi-bin
  # the Python module pendulum_tuner (python/; README "Python") and its pytest tests (SciPy's
  # differential evolution drives the cost engine there)
  pybind11-dev python3-dev python3-numpy python3-scipy python3-pytest
  # the MPI cross-host test (tests/mpi/hosts.sh): a one-node Slurm controller and daemons that
  # the test starts itself, with munge for their credentials (iproute2 and util-linux are there)
  slurm-wlm munge
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# npm ships with some nodejs builds (NodeSource's) and is a separate Debian package otherwise;
# asking apt for Debian's npm beside such a nodejs would conflict, so only when it is absent.
if ! command -v npm >/dev/null 2>&1; then
  missing+=(npm)
fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
else
  echo "setup: installing ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: run as root (or with sudo) to install packages" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# npm packages, pinned by their package-lock.json, into the project's folders (gitignored):
# uPlot for the dashboard (served by `tuner serve`), playwright-core for its browser test.
root="$(cd "$(dirname "$0")/.." && pwd)"
for dir in apps/service/web tests/serve; do
  if [ -f "$root/$dir/node_modules/.package-lock.json" ] &&
     [ ! "$root/$dir/package-lock.json" -nt "$root/$dir/node_modules/.package-lock.json" ]; then
    continue
  fi
  echo "setup: npm ci in $dir"
  (cd "$root/$dir" && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error)
done
