# plumb_core: the estimator. Links Eigen only: no DDS, threads, clocks, logging or files.
file(GLOB PLUMB_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_core STATIC ${PLUMB_CORE_SOURCES})
target_include_directories(plumb_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_core PUBLIC Eigen3::Eigen PRIVATE plumb_warnings)
target_compile_features(plumb_core PUBLIC cxx_std_17)
set_target_properties(plumb_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
