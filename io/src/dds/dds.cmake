# plumb_io_dds: the DDS adapters (Cyclone DDS C API). The ROS 2 wire types in io/idl are compiled
# by idlc at build time; only this target sees Cyclone's and the generated headers.
find_package(CycloneDDS QUIET)
if(NOT CycloneDDS_FOUND)
  message(STATUS "Cyclone DDS not found: plumb_io_dds, plumb play/echo over DDS are not built")
  return()
endif()

# SHA-256 for the ROS 2 type hashes (type_hash.cpp).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

file(GLOB PLUMB_IDL_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/io/idl/*.idl)
# ROS 2 types are final (plain CDR, XCDR1), as rmw_cyclonedds writes them.
idlc_generate(TARGET plumb_dds_types FILES ${PLUMB_IDL_FILES}
  INCLUDES ${PROJECT_SOURCE_DIR}/io/idl DEFAULT_EXTENSIBILITY final)

# One file per concept: the participant and its domain, QoS, the wire conversions (by message
# family), readers, writers, wire serialisation for tests, ROS 2 type hashes and the ROS 2 graph.
# Listed, so a dropped file is an error.
set(PLUMB_IO_DDS_SOURCES
  domain.cpp participant.cpp qos.cpp
  wire_common.cpp wire_cloud.cpp wire_motion.cpp wire_health.cpp
  reader.cpp writer.cpp serialize.cpp security.cpp type_hash.cpp graph.cpp)
list(TRANSFORM PLUMB_IO_DDS_SOURCES PREPEND ${CMAKE_CURRENT_LIST_DIR}/)
add_library(plumb_io_dds STATIC ${PLUMB_IO_DDS_SOURCES})
target_include_directories(plumb_io_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_io_dds PUBLIC plumb_io
  PRIVATE plumb_warnings plumb_dds_types CycloneDDS::ddsc OpenSSL::Crypto)
