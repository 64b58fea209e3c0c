#!/usr/bin/env bash
# Installs the Debian packages loopdetect needs, only those missing (idempotent).
# Usage: bash tools/setup.sh        (uses sudo when not root)
set -euo pipefail
packages=(build-essential cmake pkg-config libopencv-dev libeigen3-dev libceres-dev libyaml-cpp-dev
          libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev zlib1g-dev
          libpng-dev libjpeg62-turbo-dev  # PNG / JPEG decoded without OpenCV's imgcodecs (fast start-up)
          clang-14 libclang-rt-14-dev   # libFuzzer and sanitizer runtimes for tools/fuzz.sh
          pybind11-dev python3-dev python3-pytest python3-numpy python3-matplotlib python3-pil  # the Python module (python/), for /usr/bin/python3
          python3-distributed)  # loopdetect_dask (distributed sweeps, python/loopdetect_dask.py)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed" >&2
  exit 0
fi
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "setup: installing ${missing[*]}" >&2
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >&2
