# dfq-camera: the camera daemon (issue 8). OpenCV's videoio only behind dfq_capture.cpp (the
# thin C++ face of dfq_capture.h, also used by dfq-video); the daemon itself is C.
find_package(OpenCV QUIET COMPONENTS core imgproc videoio)
if(OpenCV_FOUND)
  enable_language(CXX)
  dfq_opencv_library(dfq_capture dfq_capture.cpp)
  # the option table and the timing records (also linked by fuzz_camera, which compiles
  # dfq_camera.c in)
  add_library(dfq_camera_parts STATIC dfq_camera_options.c dfq_camera_timing.c)
  target_include_directories(dfq_camera_parts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(dfq_camera_parts PUBLIC dfq_cli dfq_lcmtypes m)
  add_executable(dfq-camera dfq_camera.c)
  target_link_libraries(dfq-camera PRIVATE dfq_world_server dfq_camera_parts dfq_cli dfq_png dfq_capture
                        Threads::Threads)
  set_target_properties(dfq-camera PROPERTIES LINKER_LANGUAGE CXX)
  dfq_program(dfq-camera)
else()
  message(WARNING "OpenCV (videoio) not found (tools/install-deps installs it): dfq-camera is not built")
endif()
