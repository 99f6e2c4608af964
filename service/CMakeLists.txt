# service/: the plumbd daemon (issue "plumbd: the vehicle daemon"). Built when its sources exist.
file(GLOB PLUMB_SERVICE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(PLUMB_SERVICE_SOURCES)
  find_package(spdlog REQUIRED)
  add_library(plumb_service STATIC ${PLUMB_SERVICE_SOURCES})
  target_include_directories(plumb_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(plumb_service PUBLIC plumb_io plumb_core Threads::Threads
    PRIVATE plumb_warnings spdlog::spdlog)
  # The DDS readers and writers, when the DDS target exists (io/src/dds/dds.cmake).
  if(TARGET plumb_io_dds)
    target_link_libraries(plumb_service PUBLIC plumb_io_dds)
    target_compile_definitions(plumb_service PUBLIC PLUMB_HAVE_DDS=1)
  endif()

  # plumbd: field mode (DDS in and out) and --demo (the built-in simulator as the sensor).
  add_executable(plumbd ${CMAKE_CURRENT_SOURCE_DIR}/tools/plumbd_main.cpp)
  target_link_libraries(plumbd PRIVATE plumb_service plumb_bench plumb_warnings)
  # Where --demo finds config/sim.yaml and the loopback Cyclone XML in a build tree.
  target_compile_definitions(plumbd PRIVATE PLUMB_SOURCE_DIR_STR="${PROJECT_SOURCE_DIR}")
  # IMU over SocketCAN and the health heartbeat (io/src/can/can.cmake).
  if(TARGET plumb_io_can)
    target_link_libraries(plumbd PRIVATE plumb_io_can)
    target_compile_definitions(plumbd PRIVATE PLUMB_HAVE_CAN=1)
  endif()
  # cmake --install: binary, every rig config and the Cyclone XML under SYSCONFDIR/plumb, the
  # unit (its paths rewritten to this prefix) and the real-time drop-in. The drop-in is always
  # installed as an example under DATADIR/plumb/systemd; with PLUMB_INSTALL_REALTIME_DROPIN it is
  # also put in plumbd.service.d/, where systemd applies it.
  include(GNUInstallDirs)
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
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/plumbd.service CONTENT "${PLUMB_UNIT}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
    ${PROJECT_SOURCE_DIR}/systemd/plumbd.service)
  # systemd reads units from PREFIX/lib/systemd/system (/usr and /usr/local), never lib64/.
  set(PLUMB_UNIT_DIR lib/systemd/system)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/plumbd.service DESTINATION ${PLUMB_UNIT_DIR})
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/plumbd-realtime.conf
    DESTINATION ${CMAKE_INSTALL_DATADIR}/plumb/systemd)
  if(PLUMB_INSTALL_REALTIME_DROPIN)
    install(FILES ${PROJECT_SOURCE_DIR}/systemd/plumbd-realtime.conf
      DESTINATION ${PLUMB_UNIT_DIR}/plumbd.service.d RENAME realtime.conf)
  endif()
endif()
