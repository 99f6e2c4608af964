# SocketCAN (DESIGN.md §4): the frame codec (pure functions) and the thin raw-socket layer.
# Linux headers only, no library: libsocketcan's controller state is not needed (see
# can_socket.hpp). Included by io/CMakeLists.txt.
file(GLOB PLUMB_IO_CAN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/can/*.cpp)
add_library(plumb_io_can STATIC ${PLUMB_IO_CAN_SOURCES})
target_include_directories(plumb_io_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_io_can PUBLIC plumb_io plumb_core PRIVATE plumb_warnings)
