add_library(tuner_mpi STATIC mpi_support.cpp)
target_link_libraries(tuner_mpi PUBLIC tuner_suite)
# -DWITH_MPI=ON: mpi_support.cpp talks MPI; otherwise it is the one-process stand-in.
if(WITH_MPI)
  target_link_libraries(tuner_mpi PUBLIC MPI::MPI_CXX)
  target_compile_definitions(tuner_mpi PUBLIC TUNER_WITH_MPI=1)
endif()
