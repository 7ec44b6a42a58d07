# dfq-trainer: the trainer daemon (durable transition log, DFQ loop in a worker thread, models).
add_executable(dfq-trainer dfq_trainer.c)
target_link_libraries(dfq-trainer PRIVATE dfq_daemon_common dfq_proto dfq_cli Threads::Threads)
dfq_program(dfq-trainer)
