#!/usr/bin/env bash
# tether set-up: installs the Debian 12 packages tether needs (only those missing), configures
# and builds the Release tree in build/, then runs the demo (`tether run`).
#
#   tools/setup.sh            install + build + demo
#   tools/setup.sh --deps     install the missing packages only
#   tools/setup.sh --no-demo  install + build
set -euo pipefail

cd "$(dirname "$0")/.."

# The one list of build and test dependencies (clang-14 and its runtimes: tools/fuzz.sh).
PACKAGES=(
  build-essential cmake pkg-config ccache
  libeigen3-dev libpcl-dev libceres-dev liboctomap-dev libyaml-cpp-dev libspdlog-dev libfmt-dev
  nlohmann-json3-dev libcli11-dev libtbb-dev libcairo2-dev fonts-dejavu-core
  librosbag-storage-dev libroslz4-dev libbz2-dev libsensor-msgs-dev libnav-msgs-dev libtf2-msgs-dev
  libroscpp-dev libgeometry-msgs-dev libtf2-ros-dev libdiagnostic-msgs-dev libstd-srvs-dev ros-core
  libsqlite3-dev libzstd-dev liblz4-dev zlib1g-dev libssl-dev
  cyclonedds-dev cyclonedds-tools libfastrtps-dev fastddsgen
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-14 libclang-rt-14-dev python3
  python3-rosbag python3-sensor-msgs python3-nav-msgs python3-tf2-msgs python3-rospy python3-diagnostic-msgs python3-std-srvs nodejs
)

install_missing() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  if [ ${#missing[@]} -eq 0 ]; then
    echo "setup: all ${#PACKAGES[@]} packages are installed"
    return
  fi
  echo "setup: installing ${missing[*]}"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
}

# The test-only JavaScript tools (independent ROS 2 bag writers and Foxglove's MCAP reader:
# tests/rosbag2/package.json, also what tests/mcap reads sink/mcap's files with; the
# Foxglove WebSocket client library: tests/foxglove/package.json), from the npm registry. Debian's nodejs comes without npm (nodesource's has it built in).
install_npm_tools() {
  if ! command -v npm > /dev/null && ! dpkg-query -W -f='${Status}' npm 2>/dev/null | grep -q "install ok installed"; then
    local sudo=""
    if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends npm
  fi
  if [ ! -d tests/rosbag2/node_modules ]; then
    echo "setup: npm ci in tests/rosbag2"
    npm ci --prefix tests/rosbag2 --no-audit --no-fund --silent ||
      echo "setup: npm ci failed (no npm registry?): rosbag2_source_test and mcap_sink_test will be skipped"
  fi
  if [ ! -d tests/foxglove/node_modules ]; then
    echo "setup: npm ci in tests/foxglove"
    npm ci --prefix tests/foxglove --no-audit --no-fund --silent ||
      echo "setup: npm ci failed (no npm registry?): foxglove_sink_test will be skipped"
  fi
}

mode="${1:-}"
install_missing
install_npm_tools
[ "$mode" = "--deps" ] && exit 0

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j2
[ "$mode" = "--no-demo" ] && exit 0

echo
echo "setup: running the demo: build/bin/tether run"
build/bin/tether run
