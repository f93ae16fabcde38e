#!/usr/bin/env bash
# Installs, from Debian's packages, exactly the build and test dependencies that are missing.
# Usage: bash scripts/install-deps.sh   (as root, or with sudo available)
set -euo pipefail
packages=(
  build-essential cmake ninja-build git pkg-config
  libeigen3-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox python3 python3-numpy time
  clang libclang-rt-14-dev ccache
  libceres-dev
  pybind11-dev python3-dev python3-pytest python3-matplotlib python3-scipy python3-venv python3-setuptools python3-wheel python3-pip
  libopenmpi-dev openmpi-bin
  gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
  help2man bash-completion zsh
  chromium chromium-driver python3-selenium python3-pil
  cyclonedds-dev cyclonedds-tools
  python3-cvxopt
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
