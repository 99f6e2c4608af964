# The SocketCAN VM test (tests/can_vm): a static PID-1 test binary with the CAN codec and socket
# sources, booted with Debian's kernel under qemu by run_can_vm.sh, because the build machine's
# kernel may have no AF_CAN. Included at the end of tests/CMakeLists.txt.
set(PLUMB_CAN_VM_CACHE_DEFAULT "/var/cache/plumb/can_vm")
if(DEFINED ENV{PLUMB_CAN_VM_CACHE})
  set(PLUMB_CAN_VM_CACHE_DEFAULT "$ENV{PLUMB_CAN_VM_CACHE}")
endif()
set(PLUMB_CAN_VM_CACHE "${PLUMB_CAN_VM_CACHE_DEFAULT}" CACHE PATH
  "Kernel and CAN modules for the VM test (filled by scripts/setup_can_vm.sh)")

file(GLOB PLUMB_CAN_VM_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_LIST_DIR}/*.cpp ${PROJECT_SOURCE_DIR}/io/src/can/*.cpp)
add_executable(can_vm_init ${PLUMB_CAN_VM_SOURCES})
target_include_directories(can_vm_init PRIVATE
  ${PROJECT_SOURCE_DIR}/io/include ${PROJECT_SOURCE_DIR}/core/include)
target_link_libraries(can_vm_init PRIVATE Eigen3::Eigen GTest::gtest plumb_warnings)
# Static: the initramfs holds no libc. Sanitizer flags from PLUMB_SANITIZE cannot link statically
# and a PID 1 has nowhere to report them, so this one target drops the directory's options.
set_target_properties(can_vm_init PROPERTIES COMPILE_OPTIONS "" LINK_OPTIONS "-static")

add_test(NAME can_vm
  COMMAND ${CMAKE_CURRENT_LIST_DIR}/run_can_vm.sh $<TARGET_FILE:can_vm_init> ${PLUMB_CAN_VM_CACHE}
          ${CMAKE_CURRENT_BINARY_DIR}/can_vm)
# Alone: the heartbeat-rate and stop-latency checks time an emulated machine, which a loaded host
# slows down.
set_tests_properties(can_vm PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE)
