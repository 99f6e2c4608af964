# plumb_smoother: the LIO-SAM-class keyframe fixed-lag smoother (issue 20). Links plumb_core and
# Ceres only: no DDS, threads, clocks, logging or files. Ceres headers are heavy, so they stay in
# the .cpp files (factors.cpp, smoother.cpp); the public headers are Eigen and core only.
# plumb_smoother_config: the header of the `smoother.*` settings alone (no Ceres), which the
# config loader holds.
add_library(plumb_smoother_config INTERFACE)
target_include_directories(plumb_smoother_config INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Without Ceres (PLUMB_BUILD_SMOOTHER=OFF, e.g. the arm64 cross build: Debian 12's libceres3:arm64
# needs glog and gflags :arm64, which cannot be installed beside their amd64 twins) only the
# settings header exists; the driver then refuses `estimator.kind: smoother`.
if(NOT PLUMB_BUILD_SMOOTHER)
  return()
endif()
find_package(Ceres 2.0 REQUIRED)
file(GLOB PLUMB_SMOOTHER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_smoother STATIC ${PLUMB_SMOOTHER_SOURCES})
target_include_directories(plumb_smoother PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_smoother PUBLIC plumb_core plumb_smoother_config PRIVATE Ceres::ceres plumb_warnings)
target_compile_features(plumb_smoother PUBLIC cxx_std_17)
set_target_properties(plumb_smoother PROPERTIES POSITION_INDEPENDENT_CODE ON)
