# dfq-agent: the agent daemon (acting, transitions, model swaps, evaluation; drives episodes).
add_executable(dfq-agent dfq_agent.c)
target_link_libraries(dfq-agent PRIVATE dfq_daemon_common dfq_proto dfq_cli)
dfq_program(dfq-agent)
