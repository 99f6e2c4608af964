# plumb_bench: simulator, replay, evaluation, statistics; and the `plumb` command-line tool.
file(GLOB PLUMB_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_bench STATIC ${PLUMB_BENCH_SOURCES})
target_include_directories(plumb_bench PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Boost.Math (header-only) gives the t and normal distributions for the statistics.
find_package(Boost REQUIRED)
target_link_libraries(plumb_bench PUBLIC plumb_driver plumb_io_bag plumb_io plumb_core Threads::Threads
  PRIVATE Boost::headers plumb_warnings)
# `plumb play` and `plumb echo` speak DDS.
if(TARGET plumb_io_dds)
  target_link_libraries(plumb_bench PUBLIC plumb_io_dds)
endif()

add_executable(plumb ${CMAKE_CURRENT_SOURCE_DIR}/tools/plumb_main.cpp)
target_link_libraries(plumb PRIVATE plumb_bench plumb_warnings)
install(TARGETS plumb RUNTIME DESTINATION bin)

if(PLUMB_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB PLUMB_BENCHMARKS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*.cpp)
  foreach(src ${PLUMB_BENCHMARKS})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE plumb_bench benchmark::benchmark plumb_warnings)
  endforeach()
endif()
