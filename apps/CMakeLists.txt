# apps/: the subsystems the programs are made of, each its own library linking only what it uses,
# and the three thin mains. Arrows point down: common <- tuning <- {suite, service, cli}; plot is
# a leaf; reproduce and mpi sit on the suite.
add_subdirectory(common)     # exit codes, UsageError, signals, data paths, flag helpers
add_subdirectory(tuning)     # the glue from the cost engine to an optimiser: one request, one result
add_subdirectory(plot)       # gnuplot scripts and PNGs
add_subdirectory(suite)      # comparison suites, their statistics and reports (compare)
add_subdirectory(reproduce)  # tuner reproduce: the paper's tables and figures
add_subdirectory(mpi)        # spreading batches and suite runs over MPI ranks (or one process)
add_subdirectory(service)    # tuner serve / submit / status / fetch, the job store, the dashboard
add_subdirectory(check)      # tuner check: per-plant breakdown, Monte Carlo over the plant
add_subdirectory(cli)        # the option sets of simulate, tuner and compare
add_subdirectory(export)     # tuner export / --export-c: a tuned controller as C99 for the rig
add_subdirectory(pareto)     # tuner pareto: the trade-off of two metrics, its non-dominated set

add_executable(simulate simulate.cpp)
target_link_libraries(simulate PRIVATE tuner_cli_simulate tuner_plot)

# tuner and tuner-service are one program (tuner.cpp) built twice: tuner-service with the tuning
# service (tuner serve, submit, status, fetch: cpp-httplib with OpenSSL, and SQLite), tuner
# without those libraries, whose loading was about 10 ms of every start; tuner hands a service
# subcommand over to tuner-service beside it (exec). The MPI build keeps one program (a rank
# that has initialised MPI should not exec).
set(tuner_libraries tuner_cli_tuner tuner_mpi tuner_reproduce tuner_export tuner_check
    tuner_pareto)
add_executable(tuner-service tuner.cpp)
target_link_libraries(tuner-service PRIVATE ${tuner_libraries} tuner_service)
target_compile_definitions(tuner-service PRIVATE TUNER_WITH_SERVICE=1)
add_executable(tuner tuner.cpp)
if(WITH_MPI)
  target_link_libraries(tuner PRIVATE ${tuner_libraries} tuner_service)
  target_compile_definitions(tuner PRIVATE TUNER_WITH_SERVICE=1)
else()
  target_link_libraries(tuner PRIVATE ${tuner_libraries} tuner_service_options)
  add_dependencies(tuner tuner-service)
endif()

add_executable(compare compare.cpp)
target_link_libraries(compare PRIVATE tuner_cli_compare tuner_mpi tuner_suite)
