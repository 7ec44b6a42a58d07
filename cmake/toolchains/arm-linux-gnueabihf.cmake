# Cross toolchain for 32-bit ARM, hard float (Debian gcc-arm-linux-gnueabihf), tests under
# qemu-arm: the 32-bit target (32-bit long and size_t).
set(CMAKE_SYSTEM_PROCESSOR arm)
set(DFQ_CROSS_TRIPLE arm-linux-gnueabihf)
set(DFQ_CROSS_QEMU qemu-arm)
include(${CMAKE_CURRENT_LIST_DIR}/linux-gnu-cross.cmake)
