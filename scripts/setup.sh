#!/usr/bin/env bash
# setup.sh [--runtime | --dev]: installs the Debian packages ffr needs, only those missing.
# Idempotent; run as root (or with sudo available). Prints what it installs.
#   --runtime  what building ffr, installing it (docs/install.md) and running the pipeline and
#              the main job (make -C results) need; the build then has no test suite (CMake
#              says so: Catch2 is missing).
#   --dev      (the default) also the tests, the sanitizer and fuzz builds, the Slurm test
#              cluster and the reference generator: what CI and the README's test command use.
set -euo pipefail
mode=dev
case "${1:-}" in
  "" | --dev) mode=dev ;;
  --runtime) mode=runtime ;;
  *) echo "usage: scripts/setup.sh [--runtime | --dev]" >&2; exit 2 ;;
esac
runtime=(
  build-essential cmake git pkg-config  # compilers and make; git to fetch the repository
  libeigen3-dev        # dense linear algebra
  libsundials-dev      # CVODE: plant integration
  nlohmann-json3-dev   # JSON artifacts and configs
  libcli11-dev         # command line
  libslicot-dev libslicot0 liblapack-dev libblas-dev  # SLICOT: minimal realisation, balanced truncation, H-inf norm
  libnlopt-dev coinor-libipopt-dev  # primary design: NLopt (SLSQP) and Ipopt
  libssl-dev           # SHA-256 content hashes (OpenSSL's libcrypto)
  libmatio-dev         # ffr export: .mat files (docs/matlab.md)
  python3-matplotlib python3-numpy  # figures in results/
)
dev=(
  catch2               # unit tests (Catch2 2.x)
  clang libclang-rt-14-dev ninja-build  # the sanitizer build (scripts/sanitize.sh) and the fuzz targets
  python3-scipy python3-cvxopt  # only to REGENERATE tests/reference/ksa-references.json (scripts/reference/make_references.py); the tests read the committed file
  octave               # only the tests of ffr export: Octave loads every exported .mat (tests/export)
  slurm-wlm munge      # studies as Slurm job arrays; the single-node test cluster (scripts/slurm-local.sh)
  # issue 19: the JSON Schemas' test (tests/schema/), and the Python module ffr (python/, docs/python.md)
  python3-jsonschema pybind11-dev python3-pybind11 python3-dev
)
packages=("${runtime[@]}")
if [ "$mode" = dev ]; then packages+=("${dev[@]}"); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} Debian packages of the $mode set present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
