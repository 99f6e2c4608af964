# One GoogleTest binary per unit: tests/<folder>/<unit>_test.cpp builds <unit>_test, linked to
# that folder's library. Separate binaries keep a unit buildable on its own.
find_package(GTest REQUIRED)
include(GoogleTest)

# Real recorded data lives beside the checkout; tests skip with a message when it is absent.
get_filename_component(PLUMB_SHARED_TESTDATA "${PROJECT_SOURCE_DIR}/../shared/testdata" ABSOLUTE)

function(plumb_test_folder folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  foreach(src ${srcs})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main plumb_warnings)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${name} PRIVATE
      PLUMB_SHARED_TESTDATA="${PLUMB_SHARED_TESTDATA}"
      PLUMB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      PLUMB_BINARY_DIR="${PROJECT_BINARY_DIR}"
      PLUMB_PYTHON="/usr/bin/python3")
    # Discovery at ctest time, so building a test does not also run it. The binary's name is a
    # label, so `ctest -L` picks a subset by binary (scripts/cross_arm64.sh ci).
    gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
      PROPERTIES TIMEOUT 600 LABELS ${name} WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  endforeach()
endfunction()

plumb_test_folder(core plumb_core)
if(PLUMB_BUILD_SMOOTHER)
  plumb_test_folder(smoother plumb_smoother)
endif()
set(PLUMB_IO_TEST_LIBS plumb_io_bag plumb_io)
foreach(lib plumb_io_dds plumb_io_can)
  if(TARGET ${lib})
    list(APPEND PLUMB_IO_TEST_LIBS ${lib})
  endif()
endforeach()
plumb_test_folder(io ${PLUMB_IO_TEST_LIBS})
plumb_test_folder(io/sim plumb_io_sim plumb_io)
if(PLUMB_BUILD_BENCH)
  # Bench tests also compare replay with the daemon's pipeline (one driver).
  plumb_test_folder(bench plumb_bench plumb_service)
  # These run the `plumb` executable (the command code lives there only).
  foreach(name eval_test stats_test report_test study_test bag_info_test)
    add_dependencies(${name} plumb)
  endforeach()
  # A campaign through a real single-node Slurm started by the test (munged, slurmctld, slurmd
  # as root; scripts/slurm_local.sh). Alone: it owns the daemons' ports and times the tasks it
  # cancels and kills. Fails, not skips, without the Slurm packages scripts/setup.sh installs.
  add_test(NAME slurm_cluster
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bench/slurm_cluster_test.sh $<TARGET_FILE:plumb>
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(slurm_cluster PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE LABELS slurm)
endif()
if(TARGET plumb_service)
  plumb_test_folder(service plumb_service)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/can_vm/can_vm.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/fastdds/fastdds.cmake)
