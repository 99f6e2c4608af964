cmake_minimum_required(VERSION 3.22)
# C is enabled because Cyclone's idlc_generate emits C sources for the DDS types.
project(plumb VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PLUMB_BUILD_TESTS "Build the GoogleTest suite" ON)
# OFF: core, io (with the simulator) and the daemon only; no bench/, no tests/bench.
option(PLUMB_BUILD_BENCH "Build bench/: the plumb CLI, study tools and benchmarks" ON)
option(PLUMB_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(PLUMB_WERROR "Treat warnings as errors" OFF)
# OFF: no smoother/ (Ceres). The arm64 cross build needs it off: Debian 12's libceres3:arm64
# depends on libgoogle-glog0v6:arm64 and libgflags2.2:arm64, which have no `Multi-Arch: same`
# and would remove their amd64 twins (scripts/cross_arm64.sh).
option(PLUMB_BUILD_SMOOTHER "Build smoother/ (the keyframe smoother, needs Ceres)" ON)
# libFuzzer targets (tests/fuzz): needs clang; instruments the whole build with coverage, ASan
# and UBSan, so use a build folder of its own (scripts/fuzz.sh build).
option(PLUMB_BUILD_FUZZ "Build the libFuzzer targets (clang)" OFF)
set(PLUMB_SANITIZE "" CACHE STRING "Sanitizers: '' | address (ASan+UBSan) | thread (TSan)")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Warnings live on an interface target so the project never forces flags on its users.
add_library(plumb_warnings INTERFACE)
target_compile_options(plumb_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic>
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<CXX_COMPILER_ID:GNU>>:-Wshadow=local>  # GCC's spelling
  $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor>
  $<$<BOOL:${PLUMB_WERROR}>:-Werror>)

if(PLUMB_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(PLUMB_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT PLUMB_SANITIZE STREQUAL "")
  message(FATAL_ERROR "PLUMB_SANITIZE must be '', 'address' or 'thread'")
endif()
if(PLUMB_BUILD_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_subdirectory(core)
# The keyframe smoother (issue 20): plumb_core + Ceres, kept out of core/ (Eigen only).
# Always entered: plumb_smoother_config (the settings, no Ceres) is the config loader's; the
# smoother itself only with PLUMB_BUILD_SMOOTHER (smoother/CMakeLists.txt).
add_subdirectory(smoother)
add_subdirectory(io)
add_subdirectory(service)
if(PLUMB_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(PLUMB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PLUMB_BUILD_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz ${CMAKE_BINARY_DIR}/fuzz)
endif()

# Debian package (cpack -G DEB) and its install test: packaging/, run by scripts/package.sh.
include(${PROJECT_SOURCE_DIR}/packaging/Packaging.cmake)
