# Cross build for arm64 (aarch64) on Debian 12 with crossbuild-essential-arm64 and the
# multiarch :arm64 development packages (scripts/setup.sh with PLUMB_ARM64=1). Used by
# scripts/cross_arm64.sh:
#   cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=cmake/aarch64-linux-gnu.cmake
# The sysroot is the build machine's own root: Debian multiarch keeps the arm64 libraries in
# /usr/lib/aarch64-linux-gnu and shares the headers in /usr/include. Development packages that
# cannot be co-installed with their amd64 twin (libpcl-dev, libyaml-cpp-dev, libflann-dev,
# librosbag-storage-dev: no Multi-Arch: same) are unpacked into PLUMB_ARM64_OVERLAY instead
# (scripts/setup_arm64_overlay.sh); their libraries are the arm64 runtime packages.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(PKG_CONFIG_EXECUTABLE aarch64-linux-gnu-pkg-config CACHE FILEPATH "pkg-config for arm64")

if(NOT DEFINED PLUMB_ARM64_OVERLAY)
  if(DEFINED ENV{PLUMB_ARM64_OVERLAY})
    set(PLUMB_ARM64_OVERLAY "$ENV{PLUMB_ARM64_OVERLAY}")
  else()
    set(PLUMB_ARM64_OVERLAY /var/cache/plumb/arm64_overlay)
  endif()
endif()
# The overlay first, then the multiarch root; programs (idlc, python3) are the build machine's.
set(CMAKE_FIND_ROOT_PATH ${PLUMB_ARM64_OVERLAY} /)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
list(APPEND CMAKE_PREFIX_PATH ${PLUMB_ARM64_OVERLAY}/usr)
# Tests run under qemu's user emulation with the multiarch root's own loader
# (/lib/ld-linux-aarch64.so.1 of libc6:arm64). Not -L /usr/aarch64-linux-gnu: that prefix
# gives qemu the loader of libc6-arm64-cross (2.36-8cross1), while the loader, reading the
# build machine's /etc/ld.so.cache, maps libc.so.6 of libc6:arm64 (2.36-9+deb12u15). The two
# disagree on the private layout of ld.so's _rtld_global: pthread_create walks a stack-cache
# list head that the other loader never initialised and loops for ever, so every program
# that starts a thread hangs under emulation (the SPSC and Doorbell tests, plumb replay).
set(PLUMB_ARM64_QEMU_LD_PREFIX / CACHE PATH "qemu-aarch64-static -L prefix (the arm64 loader's root)")
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64-static;-L;${PLUMB_ARM64_QEMU_LD_PREFIX})
