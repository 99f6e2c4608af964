# The Fast DDS interoperability test (issue 14): a client of our own against Debian's
# libfastrtps-dev, with types generated at build time by Debian's fastddsgen from our own IDL
# (io/idl), talking to plumbd in a private network namespace. Without Fast DDS the ctest entry
# still exists and fails, naming what to install, so CI cannot pass without running it.
find_package(fastcdr QUIET)
find_package(fastrtps QUIET)
find_program(PLUMB_FASTDDSGEN fastddsgen)

set(_plumb_fastdds_missing "")
if(NOT fastcdr_FOUND OR NOT fastrtps_FOUND)
  string(APPEND _plumb_fastdds_missing " libfastrtps-dev")
endif()
if(NOT PLUMB_FASTDDSGEN)
  string(APPEND _plumb_fastdds_missing " fastddsgen")
endif()
if(NOT TARGET plumb_service OR NOT TARGET plumb_io_dds OR NOT PLUMB_BUILD_BENCH)
  string(APPEND _plumb_fastdds_missing " (plumbd/plumb over Cyclone DDS)")
endif()
if(NOT _plumb_fastdds_missing STREQUAL "")
  message(STATUS "Fast DDS interop test cannot be built, missing:${_plumb_fastdds_missing}")
  add_test(NAME fastdds_interop
    COMMAND sh -c "echo 'FAIL: the Fast DDS test needs:${_plumb_fastdds_missing} (scripts/setup.sh installs them)'; exit 1")
  return()
endif()

# fastddsgen writes <name>.cxx/.h and <name>PubSubTypes.cxx/.h per IDL file.
set(_gen ${CMAKE_CURRENT_BINARY_DIR}/fastdds_gen)
set(_idl_names builtin_interfaces std_msgs geometry_msgs sensor_msgs nav_msgs tf2_msgs plumb_msgs
  rmw_dds_common)
set(_idl_files "")
set(_gen_srcs "")
foreach(n ${_idl_names})
  list(APPEND _idl_files ${PROJECT_SOURCE_DIR}/io/idl/${n}.idl)
  list(APPEND _gen_srcs ${_gen}/${n}.cxx ${_gen}/${n}PubSubTypes.cxx)
endforeach()
add_custom_command(OUTPUT ${_gen_srcs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
  COMMAND ${PLUMB_FASTDDSGEN} -replace -d ${_gen} -I ${PROJECT_SOURCE_DIR}/io/idl ${_idl_files}
    > ${_gen}/fastddsgen.log
  DEPENDS ${_idl_files}
  COMMENT "fastddsgen: Fast DDS types from io/idl")
add_library(plumb_fastdds_types STATIC ${_gen_srcs})
target_include_directories(plumb_fastdds_types SYSTEM PUBLIC ${_gen})
target_link_libraries(plumb_fastdds_types PUBLIC fastrtps fastcdr)
target_compile_options(plumb_fastdds_types PRIVATE -w)  # generated code

# The same IDL with type objects (fastddsgen -typeobject): a writer of these announces XTypes
# TypeInformation, which Cyclone 0.10.2 refuses. Its own program, since the generated classes
# have the same names as the plain ones. Built without optimisation: it only has to run.
set(_gen_to ${CMAKE_CURRENT_BINARY_DIR}/fastdds_gen_typeobject)
set(_to_names builtin_interfaces std_msgs geometry_msgs sensor_msgs)
set(_to_idl "")
set(_to_srcs "")
foreach(n ${_to_names})
  list(APPEND _to_idl ${PROJECT_SOURCE_DIR}/io/idl/${n}.idl)
  list(APPEND _to_srcs ${_gen_to}/${n}.cxx ${_gen_to}/${n}PubSubTypes.cxx ${_gen_to}/${n}TypeObject.cxx)
endforeach()
add_custom_command(OUTPUT ${_to_srcs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen_to}
  COMMAND ${PLUMB_FASTDDSGEN} -typeobject -replace -d ${_gen_to} -I ${PROJECT_SOURCE_DIR}/io/idl
    ${_to_idl} > ${_gen_to}/fastddsgen.log
  # After the plain run, never beside it: two fastddsgen runs at once in this folder clobber
  # each other's preprocessed IDL ("builtin_interfaces.idl:1:0: mismatched input '<EOF>'", seen
  # once in a -j2 build).
  DEPENDS ${_to_idl} ${_gen_srcs}
  COMMENT "fastddsgen -typeobject: Fast DDS types with type objects from io/idl")
add_executable(fastdds_typeinfo_probe ${CMAKE_CURRENT_LIST_DIR}/typeinfo_probe.cpp ${_to_srcs})
target_include_directories(fastdds_typeinfo_probe SYSTEM PRIVATE ${_gen_to})
target_link_libraries(fastdds_typeinfo_probe PRIVATE fastrtps fastcdr)
target_compile_options(fastdds_typeinfo_probe PRIVATE -O0 -w)

add_executable(fastdds_interop_test ${CMAKE_CURRENT_LIST_DIR}/fastdds_interop_test.cpp)
target_link_libraries(fastdds_interop_test PRIVATE plumb_fastdds_types plumb_io_bag plumb_io_dds
  plumb_io
  GTest::gtest GTest::gtest_main plumb_warnings)
target_include_directories(fastdds_interop_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(fastdds_interop_test PRIVATE
  PLUMB_SHARED_TESTDATA="${PLUMB_SHARED_TESTDATA}"
  PLUMB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PLUMB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(fastdds_interop_test plumb plumbd fastdds_typeinfo_probe)
gtest_discover_tests(fastdds_interop_test DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 WORKING_DIRECTORY ${PROJECT_BINARY_DIR} LABELS fastdds)
