# service/: the one estimator driver (plumb_driver, no threads, no middleware: plumbd and
# `plumb replay` both run it) and the plumbd daemon around it (plumb_service: rings, threads,
# DDS and CAN adapters, logging, systemd notify).
add_library(plumb_driver STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/driver.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/any_estimator.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/worker_pool.cpp)
target_include_directories(plumb_driver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Threads: the WorkerPool the filter's matching may borrow (estimator.threads).
target_link_libraries(plumb_driver PUBLIC plumb_io plumb_core Threads::Threads
  PRIVATE plumb_warnings)
# The smoother when it is built (PLUMB_BUILD_SMOOTHER, Ceres); without it the driver runs the
# filter only and refuses `estimator.kind: smoother`.
if(TARGET plumb_smoother)
  target_sources(plumb_driver PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/any_estimator_smoother.cpp)
  target_link_libraries(plumb_driver PRIVATE plumb_smoother)
else()
  target_sources(plumb_driver PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/any_estimator_no_smoother.cpp)
endif()

set(PLUMB_SERVICE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/doorbell.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/edge.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/health_merge.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/log.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/pipeline.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/record_builder.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/ring_source.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/sd_notify.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/timing_sink.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/trajectory_sink.cpp)
find_package(spdlog REQUIRED)
add_library(plumb_service STATIC ${PLUMB_SERVICE_SOURCES})
target_include_directories(plumb_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_service PUBLIC plumb_driver plumb_io plumb_core Threads::Threads
  PRIVATE plumb_warnings spdlog::spdlog)
# The DDS edge (readers into the rings, the Odometry/Health/tf sink) when the DDS target exists
# (io/src/dds/dds.cmake), the CAN edge (IMU reader, heartbeat sink) when the CAN target does.
# Each transport is an Edge (edge.hpp) in its own file; a build without it gets the file that
# says so (edges/absent_*.cpp), so no source tests for it with the preprocessor.
function(plumb_service_edge io_target edge)
  if(TARGET ${io_target})
    target_sources(plumb_service PRIVATE ${ARGN} ${CMAKE_CURRENT_SOURCE_DIR}/src/edges/${edge}.cpp)
    target_link_libraries(plumb_service PUBLIC ${io_target})
  else()
    target_sources(plumb_service PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/edges/absent_${edge}.cpp)
  endif()
endfunction()
plumb_service_edge(plumb_io_dds dds ${CMAKE_CURRENT_SOURCE_DIR}/src/dds_io.cpp)
plumb_service_edge(plumb_io_can can ${CMAKE_CURRENT_SOURCE_DIR}/src/can_heartbeat_sink.cpp)
include(GNUInstallDirs)

# plumbd: field mode (DDS in and out) and --demo (the built-in simulator as the sensor).
add_executable(plumbd ${CMAKE_CURRENT_SOURCE_DIR}/tools/plumbd_main.cpp)
target_link_libraries(plumbd PRIVATE plumb_service plumb_io_sim plumb_warnings)
# --demo finds sim.yaml and the loopback Cyclone XML under the install prefix, or next to the
# binary (BINDIR/../etc/plumb): the build tree gets a copy of config/ there, so no path of the
# build machine is compiled in.
target_compile_definitions(plumbd PRIVATE
  PLUMB_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_SYSCONFDIR}/plumb")
file(GLOB_RECURSE PLUMB_CONFIG_TREE RELATIVE ${PROJECT_SOURCE_DIR}/config CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/config/*.yaml ${PROJECT_SOURCE_DIR}/config/*.xml)
foreach(f ${PLUMB_CONFIG_TREE})
  configure_file(${PROJECT_SOURCE_DIR}/config/${f} ${PROJECT_BINARY_DIR}/etc/plumb/${f} COPYONLY)
endforeach()
# cmake --install: binary, every rig config and the Cyclone XML under SYSCONFDIR/plumb, the
# unit (its paths rewritten to this prefix) and the real-time drop-in. The drop-in is always
# installed as an example under DATADIR/plumb/systemd; with PLUMB_INSTALL_REALTIME_DROPIN it is
# also put in plumbd.service.d/, where systemd applies it.
option(PLUMB_INSTALL_REALTIME_DROPIN "install the real-time drop-in into plumbd.service.d" OFF)
install(TARGETS plumbd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
file(GLOB PLUMB_CONFIG_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/config/*.yaml)
install(FILES ${PLUMB_CONFIG_FILES} ${PROJECT_SOURCE_DIR}/config/cyclonedds-loopback.xml
  DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/plumb)  # /etc/plumb for prefix /usr
# The files the configs include (paths relative to the including file), in their folders.
install(FILES ${PROJECT_SOURCE_DIR}/config/base/estimator.yaml
  DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/plumb/base)
install(FILES ${PROJECT_SOURCE_DIR}/config/rigs/vlp16.yaml ${PROJECT_SOURCE_DIR}/config/rigs/os1-64.yaml
  ${PROJECT_SOURCE_DIR}/config/rigs/avia.yaml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/plumb/rigs)
file(READ ${PROJECT_SOURCE_DIR}/systemd/plumbd.service PLUMB_UNIT)
string(REPLACE "/usr/local/bin/plumbd" "${CMAKE_INSTALL_FULL_BINDIR}/plumbd" PLUMB_UNIT
  "${PLUMB_UNIT}")
string(REPLACE "/etc/plumb/" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/plumb/" PLUMB_UNIT "${PLUMB_UNIT}")
string(REPLACE "/usr/local/share/doc/plumb/" "${CMAKE_INSTALL_FULL_DOCDIR}/" PLUMB_UNIT
  "${PLUMB_UNIT}")  # Documentation=: the README packaging/ installs there
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/plumbd.service CONTENT "${PLUMB_UNIT}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/systemd/plumbd.service)
# systemd reads units from PREFIX/lib/systemd/system (/usr and /usr/local), never lib64/.
set(PLUMB_UNIT_DIR lib/systemd/system)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/plumbd.service DESTINATION ${PLUMB_UNIT_DIR})
install(FILES ${PROJECT_SOURCE_DIR}/systemd/plumbd-realtime.conf
  DESTINATION ${CMAKE_INSTALL_DATADIR}/plumb/systemd)
# The `plumb` system user the unit runs as, for systemd-sysusers (PREFIX/lib/sysusers.d).
install(FILES ${PROJECT_SOURCE_DIR}/systemd/plumb.sysusers DESTINATION lib/sysusers.d
  RENAME plumb.conf)
if(PLUMB_INSTALL_REALTIME_DROPIN)
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/plumbd-realtime.conf
    DESTINATION ${PLUMB_UNIT_DIR}/plumbd.service.d RENAME realtime.conf)
endif()
