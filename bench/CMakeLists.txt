# bench/: the study toolkit above the daemon (DESIGN.md §6). One static library per folder, each
# linking only the floors below it and the folders it uses; public headers are
# include/plumb/bench/<name>.hpp, private ones sit beside their sources. Sources are listed by
# name, so a file dropped into a folder is not linked silently. The `plumb` executable alone
# holds the command-line code (tools/).
set(PLUMB_BENCH_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# common/: the JSON reader and writer, CSV cells and text files.
add_library(plumb_bench_common STATIC
  common/csv.cpp
  common/json.cpp)
target_include_directories(plumb_bench_common PUBLIC ${PLUMB_BENCH_INCLUDE})
target_link_libraries(plumb_bench_common PUBLIC plumb_io PRIVATE plumb_warnings)

# eval/: trajectory association, alignment, ATE and RMSE_z.
add_library(plumb_bench_eval STATIC eval/eval.cpp)
target_include_directories(plumb_bench_eval PUBLIC ${PLUMB_BENCH_INCLUDE})
target_link_libraries(plumb_bench_eval PUBLIC plumb_io plumb_core PRIVATE plumb_warnings)

# stats/: paired tests (TOST, Wilcoxon) and campaign statistics over run manifests.
add_library(plumb_bench_stats STATIC
  stats/campaign.cpp
  stats/stats.cpp)
target_include_directories(plumb_bench_stats PUBLIC ${PLUMB_BENCH_INCLUDE})
# Boost.Math (header-only) gives the t and normal distributions for the statistics.
find_package(Boost REQUIRED)
target_link_libraries(plumb_bench_stats PUBLIC plumb_bench_common plumb_io
  PRIVATE Boost::headers plumb_warnings)

# replay/: the estimator over a recorded stream, with its outputs and evaluation.
# It runs the daemon's estimator driver (service/'s plumb_driver), so replay times the field code.
add_library(plumb_bench_replay STATIC replay/replay.cpp replay/replay_manifest.cpp)
target_include_directories(plumb_bench_replay PUBLIC ${PLUMB_BENCH_INCLUDE})
target_link_libraries(plumb_bench_replay PUBLIC plumb_driver plumb_bench_eval plumb_bench_common
  plumb_io plumb_core Threads::Threads PRIVATE plumb_warnings)

# sim/: a simulated drive into a ROS1 bag (the simulator itself is io's plumb_io_sim).
add_library(plumb_bench_sim STATIC sim/write_bag.cpp)
target_include_directories(plumb_bench_sim PUBLIC ${PLUMB_BENCH_INCLUDE})
target_link_libraries(plumb_bench_sim PUBLIC plumb_io_sim plumb_io_bag plumb_io
  PRIVATE plumb_warnings)

# study/: campaigns (expansion, running, admission), the runtime audit and the report.
find_package(yaml-cpp REQUIRED)
add_library(plumb_bench_study STATIC
  study/admission.cpp
  study/campaign.cpp
  study/jobs_csv.cpp
  study/report.cpp
  study/report_accuracy.cpp
  study/report_cells.cpp
  study/report_runtime.cpp
  study/report_traces.cpp
  study/run.cpp
  study/runtime_audit.cpp
  study/slurm.cpp)
target_include_directories(plumb_bench_study PUBLIC ${PLUMB_BENCH_INCLUDE})
target_link_libraries(plumb_bench_study PUBLIC plumb_bench_stats plumb_bench_eval
  plumb_bench_common plumb_io plumb_core PRIVATE yaml-cpp plumb_warnings)

# Everything above, for the tests.
add_library(plumb_bench INTERFACE)
target_link_libraries(plumb_bench INTERFACE plumb_bench_study plumb_bench_replay plumb_bench_sim
  plumb_bench_stats plumb_bench_eval plumb_bench_common)

# tools/: `plumb <command>`, one cmd_*.cpp per command.
add_executable(plumb
  tools/cli.cpp
  tools/cmd_bag.cpp
  tools/cmd_echo.cpp
  tools/cmd_eval.cpp
  tools/cmd_play.cpp
  tools/cmd_replay.cpp
  tools/cmd_report.cpp
  tools/cmd_sim.cpp
  tools/cmd_stats.cpp
  tools/cmd_study.cpp
  tools/plumb_main.cpp)
target_link_libraries(plumb PRIVATE plumb_bench plumb_io_bag plumb_warnings)
# `plumb play` and `plumb echo` speak DDS.
if(TARGET plumb_io_dds)
  target_link_libraries(plumb PRIVATE plumb_io_dds)
endif()
install(TARGETS plumb RUNTIME DESTINATION bin)

if(PLUMB_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  # Microbenchmarks of the core: they link plumb_core and nothing of bench.
  foreach(name bench_iekf bench_voxel_map)
    add_executable(${name} benchmarks/${name}.cpp)
    target_link_libraries(${name} PRIVATE plumb_core benchmark::benchmark plumb_warnings)
  endforeach()
  # The keyframe smoother beside the filter on a simulated drive (a plain timing program; it
  # shares the tests' room simulator).
  if(PLUMB_BUILD_SMOOTHER)
    add_executable(bench_smoother benchmarks/bench_smoother.cpp)
    target_include_directories(bench_smoother PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_link_libraries(bench_smoother PRIVATE plumb_smoother plumb_core plumb_warnings)
  endif()
endif()
