# One GoogleTest binary per source folder; tests/<folder>/*_test.cpp are its units.
find_package(GTest REQUIRED)
include(GoogleTest)

# Real recorded data lives beside the checkout; tests skip with a message when it is absent.
get_filename_component(PLUMB_SHARED_TESTDATA "${PROJECT_SOURCE_DIR}/../shared/testdata" ABSOLUTE)

function(plumb_test_binary name folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main plumb_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    PLUMB_SHARED_TESTDATA="${PLUMB_SHARED_TESTDATA}"
    PLUMB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PLUMB_BINARY_DIR="${PROJECT_BINARY_DIR}"
    PLUMB_PYTHON="/usr/bin/python3")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
endfunction()

plumb_test_binary(plumb_core_tests core plumb_core)
plumb_test_binary(plumb_io_tests io plumb_io_bag plumb_io)
plumb_test_binary(plumb_bench_tests bench plumb_bench)
if(TARGET plumb_service)
  plumb_test_binary(plumb_service_tests service plumb_service)
endif()
