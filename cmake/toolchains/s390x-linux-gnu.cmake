# Cross toolchain for IBM Z, 64-bit big-endian (Debian gcc-s390x-linux-gnu), tests under
# qemu-s390x: the target where the model files' little-endian byte order is really tested.
set(CMAKE_SYSTEM_PROCESSOR s390x)
set(DFQ_CROSS_TRIPLE s390x-linux-gnu)
set(DFQ_CROSS_QEMU qemu-s390x)
include(${CMAKE_CURRENT_LIST_DIR}/linux-gnu-cross.cmake)
