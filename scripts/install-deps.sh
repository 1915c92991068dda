#!/usr/bin/env bash
# Installs every build, test and run dependency of BDRL from Debian bookworm's archive.
# Idempotent: packages already present are skipped; uses sudo when not root.
#   install-deps.sh [--tests]   --tests adds what only the test suite needs: a single-node Slurm
#   (slurmctld, slurmd, slurm-client, munge) that the Slurm grid test starts in a temporary
#   folder. Debian enables their system services at install; none is configured by BDRL.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  liblcm-dev liblcm-bin liblcm-java default-jdk-headless libjchart2d-java
  libmujoco-dev libeigen3-dev libosmesa6-dev libncurses-dev
  libavcodec-dev libavformat-dev libavutil-dev libswscale-dev ffmpeg zlib1g-dev
  libcli11-dev libyaml-cpp-dev libspdlog-dev libfmt-dev nlohmann-json3-dev libssl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  iproute2 util-linux tmux gnuplot-nox clang-format python3 clang libclang-rt-14-dev ccache
)

if [ "${1:-}" = --tests ]; then
  PACKAGES+=(slurmctld slurmd slurm-client munge)
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

export DEBIAN_FRONTEND=noninteractive
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
else
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# Debian's liblcm 1.3.1 is patched (docs/lcm.md): its C library is rebuilt from Debian's lcm
# source package with third_party/lcm/*.patch, and Debian's own liblcm1, liblcm-dev, liblcm-bin
# and liblcm-java packages are installed again with that library in place, version
# <debian>+bdrl1 and the patches' checksum in /usr/share/doc/liblcm1/bdrl-patch.sha256, so this
# is skipped once done and redone when the patches change.
"$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/third_party/lcm/install-patched-lcm.sh"
