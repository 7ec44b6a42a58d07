# The trainer: the daemon dfq-trainer (durable transition log, DFQ loop in a worker thread,
# models) and dfq-log (its logs and models checked, a run re-trained offline), which share
# dfq_trainer_core: a log read back by sequence number, the run folder and one update, and the
# DFQ-loop options.
add_library(dfq_trainer_core STATIC dfq_trainer_scan.c dfq_trainer_run.c dfq_trainer_options.c)
target_include_directories(dfq_trainer_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dfq_trainer_core PUBLIC dfq_daemon_common dfq_proto dfq_cli)
add_executable(dfq-trainer dfq_trainer.c dfq_trainer_bus.c dfq_trainer_store.c dfq_trainer_worker.c
               dfq_trainer_models.c dfq_trainer_task.c)
target_link_libraries(dfq-trainer PRIVATE dfq_trainer_core Threads::Threads)
dfq_program(dfq-trainer)
add_executable(dfq-log dfq_log.c)
target_link_libraries(dfq-log PRIVATE dfq_trainer_core)
dfq_program(dfq-log)
