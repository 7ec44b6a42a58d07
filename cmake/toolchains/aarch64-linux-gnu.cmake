# Cross toolchain for 64-bit ARM (Debian gcc-aarch64-linux-gnu), tests under qemu-aarch64.
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(DFQ_CROSS_TRIPLE aarch64-linux-gnu)
set(DFQ_CROSS_QEMU qemu-aarch64)
include(${CMAKE_CURRENT_LIST_DIR}/linux-gnu-cross.cmake)
