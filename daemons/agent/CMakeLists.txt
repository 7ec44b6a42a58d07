# dfq-agent: the agent daemon (acting, transitions, model swaps, evaluation; drives episodes),
# one file per concern (dfq_agent.h).
add_executable(dfq-agent dfq_agent.c dfq_agent_options.c dfq_agent_episodes.c dfq_agent_eval.c
               dfq_agent_transitions.c dfq_agent_models.c dfq_agent_report.c dfq_agent_task.c)
target_link_libraries(dfq-agent PRIVATE dfq_daemon_common dfq_proto dfq_cli)
dfq_program(dfq-agent)
