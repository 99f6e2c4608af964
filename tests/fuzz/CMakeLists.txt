# libFuzzer targets (PLUMB_BUILD_FUZZ=ON, clang only), one per input surface. The whole build
# is instrumented for coverage (fuzzer-no-link) with ASan and UBSan (top-level CMakeLists.txt);
# each target links libFuzzer's main. `ctest` here replays each target's committed seed corpus
# (tests/fuzz/corpus/TARGET) and the inputs of the crashes found (tests/fuzz/regressions/TARGET),
# then fuzzes from them for PLUMB_FUZZ_TEST_SECONDS; scripts/fuzz.sh
# runs long campaigns. The corpus generator make_corpus writes the seeds from our own encoders.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PLUMB_BUILD_FUZZ needs clang (libFuzzer): configure with "
                      "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
endif()
set(PLUMB_FUZZ_TEST_SECONDS 10 CACHE STRING "seconds each fuzz target runs in its ctest entry")

# target name -> libraries
set(PLUMB_FUZZ_pointcloud2 plumb_io_bag plumb_io)
set(PLUMB_FUZZ_livox plumb_io_bag plumb_io)
set(PLUMB_FUZZ_imu plumb_io_bag plumb_io)
set(PLUMB_FUZZ_can plumb_io_can plumb_io)
set(PLUMB_FUZZ_bag plumb_io_bag plumb_io)
set(PLUMB_FUZZ_mcap plumb_io_bag plumb_io)
set(PLUMB_FUZZ_config plumb_io)
set(PLUMB_FUZZ_dds plumb_io_dds plumb_io)
set(PLUMB_FUZZ_trajectory plumb_io)
set(PLUMB_FUZZ_estimator plumb_core)
set(PLUMB_FUZZ_TARGETS pointcloud2 livox imu can bag mcap config dds trajectory estimator)

add_custom_target(plumb_fuzz)
foreach(t ${PLUMB_FUZZ_TARGETS})
  add_executable(${t}_fuzz ${t}_fuzz.cpp)
  target_link_libraries(${t}_fuzz PRIVATE ${PLUMB_FUZZ_${t}} plumb_warnings)
  target_include_directories(${t}_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${t}_fuzz PRIVATE PLUMB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(${t}_fuzz PRIVATE -fsanitize=fuzzer)
  add_dependencies(plumb_fuzz ${t}_fuzz)
  add_test(NAME fuzz_${t}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_target.sh $<TARGET_FILE:${t}_fuzz>
            ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t}
            ${PLUMB_FUZZ_TEST_SECONDS})
  set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()

# Writes the seed corpus (run by scripts/fuzz.sh corpus; the output is committed).
add_executable(make_corpus make_corpus.cpp)
target_link_libraries(make_corpus PRIVATE plumb_io_dds plumb_io_bag plumb_io_can plumb_io_sim
  plumb_io plumb_warnings)
target_include_directories(make_corpus PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(make_corpus PRIVATE PLUMB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PLUMB_SHARED_TESTDATA="${PROJECT_SOURCE_DIR}/../shared/testdata")
add_dependencies(plumb_fuzz make_corpus)
