# dfq_package.cmake: what `cmake --install` adds beyond the targets' own install rules (lib/,
# the programs of cmake/dfq_install.cmake, lcmtypes/): the CMake package (dfqConfig.cmake,
# dfqConfigVersion.cmake, dfqTargets.cmake with the namespace dfq::), dfq.pc, the launcher
# scripts' layout helper and version, the docs; and CPack's Debian package (cpack -G DEB).
# The layout and how each part is used: docs/install.md.
include(CMakePackageConfigHelpers)
set(DFQ_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/dfq)
install(EXPORT dfqTargets NAMESPACE dfq:: DESTINATION ${DFQ_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/dfqConfig.cmake.in
  ${PROJECT_BINARY_DIR}/dfqConfig.cmake INSTALL_DESTINATION ${DFQ_CMAKE_DIR})
# SameMinorVersion: as the SOVERSION, before 1.0 a minor version may change the ABI.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/dfqConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/dfqConfig.cmake ${PROJECT_BINARY_DIR}/dfqConfigVersion.cmake
        DESTINATION ${DFQ_CMAKE_DIR})

file(RELATIVE_PATH DFQ_PC_PREFIX_FROM_PCDIR /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
configure_file(${PROJECT_SOURCE_DIR}/cmake/dfq.pc.in ${PROJECT_BINARY_DIR}/dfq.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/dfq.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

if(DFQ_BUILD_PROGRAMS)
  # tools/dfq-layout.sh finds `version` beside itself when installed.
  file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/share/version CONTENT "@PROJECT_VERSION@\n" @ONLY)
  install(FILES ${PROJECT_SOURCE_DIR}/tools/dfq-layout.sh ${PROJECT_SOURCE_DIR}/tools/dfq-supervise.sh
          ${PROJECT_BINARY_DIR}/share/version DESTINATION ${CMAKE_INSTALL_DATADIR}/dfq)
  if(DFQ_BUILD_SYSTEM) # the lcm-logger the launchers use (tools/CMakeLists.txt)
    install(FILES ${PROJECT_BINARY_DIR}/tools/dfq-programs.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/dfq)
  endif()
endif()
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/HACKING.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)

# The Debian package dfq_VERSION_ARCH.deb: everything above under /usr. Its library
# dependencies come from dpkg-shlibdeps; the scripts' programs are named here: lcm-logger
# (dfq-run, dfq-soak), ip and unshare (dfq-netns), nsenter (dfq-hosts); dfq-camera-run's X
# server and GStreamer plugins are recommended.
set(CPACK_PACKAGE_NAME dfq)
set(CPACK_PACKAGE_VENDOR "DFQ")
set(CPACK_PACKAGE_CONTACT "DFQ developers <dfq@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Deep Fitted Q-Iteration: reinforcement learning on camera images (Lange and Riedmiller 2010)")
set(CPACK_PACKAGE_DESCRIPTION
    "libdfq (deep autoencoders, RProp, Fitted Q-Iteration, the grid world), its headers, CMake and pkg-config files, the LCM daemons (render, agent, trainer, screen, camera), the tools and the launcher dfq-run.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "bash, liblcm-bin, iproute2, util-linux")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "xvfb, gstreamer1.0-plugins-base, gstreamer1.0-plugins-good")
# the C headers of the message types (include/dfq/lcmtypes) include LCM's
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "liblcm-dev")
set(CPACK_GENERATOR DEB)
include(CPack)
