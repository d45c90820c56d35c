#!/usr/bin/env bash
# Installs the Debian 12 packages onral needs, only when some are missing.
# Idempotent: a second run with everything present does nothing and prints nothing.
# `install-deps.sh slurm`: instead, a local Slurm and munge (only for make test-slurm).
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libgtest-dev libgmock-dev libbenchmark-dev
  libeigen3-dev libsvm-dev libopencv-dev libpcl-dev libceres-dev
  libcli11-dev nlohmann-json3-dev libsndfile1-dev libfftw3-dev libpng-dev libjpeg-dev
  gnuplot-nox python3 curl ca-certificates clang-format
)
case ${1:-} in
  "") ;;
  slurm) packages=(slurm-wlm munge) ;;
  *) echo "install-deps: unknown set '$1' (none, or slurm)" >&2; exit 2 ;;
esac

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}" >&2
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
