# plumb_io: adapters between wire formats and the core's plain structs. Each external library
# stays private to the one target (and, for PCL, the one .cpp) that needs it.
find_package(yaml-cpp REQUIRED)
find_package(PCL 1.10 REQUIRED COMPONENTS common filters)
# Debian's rosbag_storage.pc requires a pluginlib.pc that Debian does not ship: find the
# libraries one by one instead.
set(PLUMB_ROSBAG_LIBS "")
foreach(lib rosbag_storage roslz4 rostime cpp_common roscpp_serialization console_bridge)
  find_library(PLUMB_LIB_${lib} ${lib} REQUIRED)
  list(APPEND PLUMB_ROSBAG_LIBS ${PLUMB_LIB_${lib}})
endforeach()
find_package(Boost REQUIRED COMPONENTS filesystem)

# Decoders, config, preprocessing, stream modifiers, Source: no middleware.
file(GLOB PLUMB_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/common/*.cpp)
add_library(plumb_io STATIC ${PLUMB_IO_SOURCES})
target_include_directories(plumb_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_io PUBLIC plumb_core PRIVATE plumb_warnings yaml-cpp ${PCL_LIBRARIES})
# PCL headers are needed by voxel_downsample.cpp only; its definitions stay private.
target_include_directories(plumb_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(plumb_io PRIVATE ${PCL_DEFINITIONS})

# ROS1 bag reading and writing (Debian's librosbag-storage). The only target that sees the
# rosbag headers, which pull in pluginlib and class_loader.
file(GLOB PLUMB_IO_BAG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/bag/*.cpp)
add_library(plumb_io_bag STATIC ${PLUMB_IO_BAG_SOURCES})
target_include_directories(plumb_io_bag PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(plumb_io_bag SYSTEM PRIVATE
  /usr/include/pluginlib /usr/include/class_loader /usr/include/ament_index_cpp
  /usr/include/rcpputils /usr/include/rcutils)
target_link_libraries(plumb_io_bag PUBLIC plumb_io PRIVATE plumb_warnings ${PLUMB_ROSBAG_LIBS} Boost::filesystem)
