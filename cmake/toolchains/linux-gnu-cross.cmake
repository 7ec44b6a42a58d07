# The shared part of the cross toolchain files beside it (docs/embedded.md): Debian's cross
# compiler DFQ_CROSS_TRIPLE-gcc, the target's libc from /usr/DFQ_CROSS_TRIPLE, Check from
# DFQ_CROSS_DEPS (unpacked there by tools/install-cross-deps) or else from the multiarch
# directories, and ctest running every test program under qemu-user (DFQ_CROSS_QEMU).
# The including file sets CMAKE_SYSTEM_PROCESSOR, DFQ_CROSS_TRIPLE and DFQ_CROSS_QEMU.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_C_COMPILER ${DFQ_CROSS_TRIPLE}-gcc)

# Passed on to the try_compile projects, which read this file too.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES DFQ_CROSS_DEPS)
set(CMAKE_FIND_ROOT_PATH /usr/${DFQ_CROSS_TRIPLE})
if(DFQ_CROSS_DEPS)
  list(APPEND CMAKE_FIND_ROOT_PATH ${DFQ_CROSS_DEPS})
  set(ENV{PKG_CONFIG_SYSROOT_DIR} ${DFQ_CROSS_DEPS})
  set(ENV{PKG_CONFIG_LIBDIR} ${DFQ_CROSS_DEPS}/usr/lib/${DFQ_CROSS_TRIPLE}/pkgconfig)
else()
  set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/${DFQ_CROSS_TRIPLE}/pkgconfig:/usr/share/pkgconfig)
endif()
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# -L: the target's dynamic loader and libc come from the cross compiler's libc package.
set(CMAKE_CROSSCOMPILING_EMULATOR ${DFQ_CROSS_QEMU} -L /usr/${DFQ_CROSS_TRIPLE})
