#!/usr/bin/env bash
# Installs every Debian 12 package plumb needs, then configures and builds it.
# Usage: scripts/setup.sh [build-dir]   (default: build). Run as root or with sudo available.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git
  # core: linear algebra only
  libeigen3-dev
  # io/: DDS (C API + idlc code generator), ROS1 bags and message definitions
  cyclonedds-dev cyclonedds-tools
  # tests/fastdds: interoperability with eProsima Fast DDS (ROS 2's default middleware): the
  # library and its IDL code generator, which builds the test client's types from io/idl
  libfastrtps-dev fastddsgen
  # io/: SHA-256 (libcrypto) for the ROS 2 type description hashes in USER_DATA
  libssl-dev
  librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev
  # smoother/: the keyframe fixed-lag smoother's optimiser (issue 20); core/ stays Eigen-only
  libceres-dev
  # io/: rosbag2 storages without ROS: sqlite3, and MCAP chunks compressed with zstd or lz4
  libsqlite3-dev libzstd-dev liblz4-dev
  # io/: input downsampling (VoxelGrid, filters component)
  libpcl-dev
  # service/: config, logging, systemd notify protocol checks
  libyaml-cpp-dev libspdlog-dev libfmt-dev systemd
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # bench/: statistics
  libboost-math-dev
  # cross-checks and plots run by tests/bench with /usr/bin/python3
  python3-rosbag python3-numpy python3-scipy python3-matplotlib
  # network namespaces for DDS tests
  iproute2 util-linux
  # fuzzing (tests/fuzz): clang's libFuzzer with ASan and UBSan
  clang
  # SocketCAN VM test (tests/can_vm): qemu boots Debian's kernel from an initramfs
  qemu-system-x86 cpio xz-utils
  # Slurm campaign test (tests/bench/slurm_cluster_test.sh): a real one-node Slurm started by
  # scripts/slurm_local.sh (munged, slurmctld, slurmd; sbatch, squeue, scontrol, scancel)
  slurmctld slurmd slurm-client munge
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${packages[@]}"

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
$SUDO "$here/scripts/setup_can_vm.sh" "${PLUMB_CAN_VM_CACHE:-/var/cache/plumb/can_vm}"
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3
cmake --build "$build" --parallel "$(nproc)"
