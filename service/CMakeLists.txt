# service/: the plumbd daemon (issue "plumbd: the vehicle daemon"). Built when its sources exist.
file(GLOB PLUMB_SERVICE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(PLUMB_SERVICE_SOURCES)
  add_library(plumb_service STATIC ${PLUMB_SERVICE_SOURCES})
  target_include_directories(plumb_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(plumb_service PUBLIC plumb_io plumb_core Threads::Threads
    PRIVATE plumb_warnings)
endif()
