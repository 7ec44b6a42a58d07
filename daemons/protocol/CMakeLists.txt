# dfq_proto: the agent-trainer protocol shared by the daemons, tools and tests: allocation-free
# views of untrusted messages, episode boundaries, the trainer's durable transition log.
add_library(dfq_proto STATIC dfq_proto.c)
target_include_directories(dfq_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dfq_proto PUBLIC dfq dfq_lcmtypes PkgConfig::LCM m)
