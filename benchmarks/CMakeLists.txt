add_executable(rollout_bench rollout_bench.cpp)
# Pagmo::pagmo: BM_PagmoPsoGenRealistic runs pagmo's own pso_gen beside the project's PSO (a
# benchmark may link it; the programs load it from the plug-in, plugin/).
target_link_libraries(rollout_bench PRIVATE tuner_core tuner_optimizers tuner_check benchmark::benchmark TBB::tbb
                      Pagmo::pagmo)
target_compile_definitions(rollout_bench PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The per-batch cost of MPI (README "Running on a cluster with MPI"); run under mpirun.
if(WITH_MPI)
  add_executable(mpi_bench mpi_bench.cpp)
  target_link_libraries(mpi_bench PRIVATE tuner_mpi benchmark::benchmark)
  target_compile_definitions(mpi_bench PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
