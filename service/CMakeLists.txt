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
  install(TARGETS plumbd RUNTIME DESTINATION bin)
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/plumbd.service DESTINATION lib/systemd/system
    OPTIONAL)
  install(FILES ${PROJECT_SOURCE_DIR}/config/plumbd.yaml DESTINATION etc/plumb OPTIONAL)
endif()
