# dfq_proto: the agent-trainer protocol shared by the daemons, tools and tests: allocation-free
# views of untrusted messages, episode boundaries, and LCM event logs that lose nothing
# (dfq_eventlog: the trainer's transition log, the agent's spool, every log reader).
# dfq_transfer: the model transfer (chunk request and serve), both ends, without LCM.
add_library(dfq_proto STATIC dfq_proto.c dfq_eventlog.c dfq_transfer.c)
target_include_directories(dfq_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dfq_proto PUBLIC dfq dfq_lcmtypes PkgConfig::LCM m)
