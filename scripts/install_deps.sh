#!/usr/bin/env bash
# Installs the Debian 12 packages the project needs, only those that are missing.
# Safe to run repeatedly; does nothing (and needs no network) when all are present.
# Usage: scripts/install_deps.sh [--check]   (--check: list what is missing, exit 1 if any)
#        scripts/install_deps.sh --fuzz [--check]   the fuzzing list instead (`make fuzz`)
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config
  libeigen3-dev nlohmann-json3-dev libopencv-dev libopencv-contrib-dev libembree-dev
  libpcl-dev libceres-dev libfcl-dev colmap
  cyclonedds-dev cyclonedds-tools libzstd-dev liblz4-dev libdraco-dev iproute2
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-format clang-tidy
  python3-numpy python3-matplotlib python3-opencv python3-venv
)

# Fuzzing (issue 17, `make fuzz`): clang 14, its libFuzzer/sanitizer runtimes and its OpenMP (the
# whole project configures with clang there; anatomy/ needs OpenMP); not installed by
# default.
FUZZ_PACKAGES=(clang-14 libclang-rt-14-dev libomp-14-dev)
if [[ "${1:-}" == "--fuzz" ]]; then
  PACKAGES=("${FUZZ_PACKAGES[@]}")
  shift
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ "${1:-}" == "--check" ]]; then
  if ((${#missing[@]})); then echo "missing: ${missing[*]}"; exit 1; fi
  echo "all ${#PACKAGES[@]} packages present"; exit 0
fi

if ((${#missing[@]} == 0)); then
  echo "[deps] all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "[deps] installing ${#missing[@]} missing packages: ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "[deps] error: not root and no sudo; install: ${missing[*]}" >&2; exit 2; }
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "[deps] done"
