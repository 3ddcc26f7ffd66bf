#!/usr/bin/env bash
# Installs the Debian packages ffr needs, only those missing. Idempotent; run as root
# (or with sudo available). Prints what it installs.
set -euo pipefail
packages=(
  build-essential cmake git pkg-config
  libeigen3-dev        # dense linear algebra, MatrixFunctions (expm oracle in tests)
  libsundials-dev      # CVODE: plant integration
  nlohmann-json3-dev   # JSON artifacts and configs
  libcli11-dev         # command line
  libslicot-dev libslicot0 liblapack-dev libblas-dev  # SLICOT: minimal realisation, balanced truncation, H-inf norm
  libnlopt-dev coinor-libipopt-dev  # primary design: NLopt (SLSQP) and Ipopt
  catch2               # unit tests (Catch2 2.x)
  clang libclang-rt-14-dev ninja-build  # the sanitizer build (scripts/sanitize.sh) and the fuzz targets
  python3-matplotlib python3-numpy  # figures in results/
  python3-scipy python3-cvxopt  # only to REGENERATE tests/reference/ksa-references.json (scripts/reference/make_references.py); the tests read the committed file
  slurm-wlm munge      # studies as Slurm job arrays; the single-node test cluster (scripts/slurm-local.sh)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} Debian packages present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
