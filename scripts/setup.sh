#!/usr/bin/env bash
# Installs every Debian 12 package plumb needs, then configures and builds it.
# Usage: scripts/setup.sh [build-dir]   (default: build). Run as root or with sudo available.
# PLUMB_ARM64=1 also installs the arm64 cross-build packages and overlay (scripts/cross_arm64.sh;
# scripts/test.sh asks for them unless PLUMB_ARM64_CI=0). Default 0: a user's machine does not need them.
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
  # io/: input downsampling: PCL's VoxelGrid (filters component; preprocess.voxel_impl: pcl, the
  # reference) and Boost.Sort's integer_sort, header-only, for plumb's own grid (the default)
  libpcl-dev libboost-dev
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
  # Debian packages (packaging/): cpack's DEB generator runs dpkg-shlibdeps (dpkg-dev); the
  # package test installs into a debootstrap root (scripts/setup_deb_root.sh)
  dpkg-dev debootstrap
)
# arm64 cross build (cmake/aarch64-linux-gnu.cmake, scripts/cross_arm64.sh): the cross compiler,
# qemu's user emulation for the tests, and the :arm64 multiarch packages that Debian 12 can
# co-install with the amd64 ones (Multi-Arch: same). Headers are shared (/usr/include); idlc
# stays the amd64 one. The -dev packages that cannot be co-installed (libpcl-dev, libyaml-cpp-dev,
# libflann-dev: no Multi-Arch: same; librosbag-storage-dev: needs the Architecture: all
# pluginlib-dev, which is not Multi-Arch: foreign) get only their arm64 runtime libraries here;
# scripts/setup_arm64_overlay.sh unpacks their development files into an overlay folder.
# smoother/ is not cross-built (PLUMB_BUILD_SMOOTHER=OFF): libceres3:arm64 needs
# libgoogle-glog0v6:arm64 and libgflags2.2:arm64, which are not Multi-Arch: same either and
# would remove the amd64 glog and gflags that the amd64 build's Ceres needs.
arm64_packages=(
  crossbuild-essential-arm64 qemu-user-static
  libspdlog-dev:arm64 libfmt-dev:arm64 libgtest-dev:arm64 libgmock-dev:arm64
  cyclonedds-dev:arm64 libroslz4-dev:arm64 libroscpp-core-dev:arm64 libconsole-bridge-dev:arm64
  liblz4-dev:arm64 libbenchmark-dev:arm64
  # io/: rosbag2 sqlite3 and MCAP (zstd, lz4), SHA-256 of the DDS type descriptions (libcrypto)
  libsqlite3-dev:arm64 libzstd-dev:arm64 libssl-dev:arm64
  libboost-dev:arm64 libboost-filesystem-dev:arm64 libboost-date-time-dev:arm64
  libboost-iostreams-dev:arm64 libboost-serialization-dev:arm64
  libboost-program-options-dev:arm64 libboost-regex-dev:arm64
  # runtime libraries behind the overlay's development files
  libyaml-cpp0.7:arm64 libflann1.9:arm64 librosbag-storage4d:arm64
  libpcl-common1.13:arm64 libpcl-filters1.13:arm64 libpcl-kdtree1.13:arm64
  libpcl-search1.13:arm64 libpcl-octree1.13:arm64 libpcl-sample-consensus1.13:arm64
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
if [ "${PLUMB_ARM64:-0}" != 0 ] && ! dpkg --print-foreign-architectures | grep -qx arm64; then
  $SUDO dpkg --add-architecture arm64
fi
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${packages[@]}"
if [ "${PLUMB_ARM64:-0}" != 0 ]; then
  $SUDO apt-get install -y --no-install-recommends "${arm64_packages[@]}"
  $SUDO "$(dirname "${BASH_SOURCE[0]}")/setup_arm64_overlay.sh" \
    "${PLUMB_ARM64_OVERLAY:-/var/cache/plumb/arm64_overlay}"
fi

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
$SUDO "$here/scripts/setup_can_vm.sh" "${PLUMB_CAN_VM_CACHE:-/var/cache/plumb/can_vm}"
# The clean Debian root the package test installs into (cached tarball, network once).
$SUDO "$here/scripts/setup_deb_root.sh" "${PLUMB_DEB_ROOT_CACHE:-/var/cache/plumb/deb_root}"
# PLUMB_CMAKE_ARGS: extra configure options (scripts/test.sh: prefix /usr, for the package test).
# shellcheck disable=SC2086
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3 \
  ${PLUMB_CMAKE_ARGS:-}
cmake --build "$build" --parallel "$(nproc)"
