#!/usr/bin/env bash
# Installs sprayplan's build and test dependencies from Debian 12's packages.
# Idempotent: it asks apt only for what dpkg does not already report as installed,
# and refreshes the package lists only when something is missing.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # geometry, numerics
  libeigen3-dev libassimp-dev libembree-dev libomp-dev
  libnanoflann-dev liblbfgspp-dev libmetis-dev
  # command line and file formats
  libcli11-dev nlohmann-json3-dev zlib1g-dev
  # headless OpenGL through EGL on Mesa (llvmpipe here, a GPU driver in a plant)
  libegl-dev libopengl-dev libgl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri
  # DDS middleware
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  # DDS-Security: the cell's PKI (deploy/security/make-pki.sh) and the check of a participant's
  # security folder before Fast DDS reads it; tcpdump captures the wire in the security tests
  openssl libssl-dev tcpdump
  # a second DDS vendor: sprayplan-cyclone-client (Eclipse Cyclone DDS 0.10, its idlc)
  cyclonedds-dev cyclonedds-tools
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev iproute2 python3
  # report.html test: a headless browser opens it; libpng reads its screenshot
  chromium libpng-dev
  # the Debian package: its man page from --help, dpkg-shlibdeps for its dependencies
  help2man dpkg-dev
  # build guards: .clang-format and .clang-tidy (tests/format_check.sh, tests/tidy_check.sh)
  clang-format clang-tidy
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo=""
if [[ $(id -u) -ne 0 ]]; then sudo="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -q
$sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
