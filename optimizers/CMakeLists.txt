add_library(tuner_optimizers
  optimizer.cpp
  pso.cpp
  nlopt_optimizer.cpp
  pagmo_optimizer.cpp
  auto_optimizer.cpp
  multistage.cpp
  registry.cpp
  history.cpp
  stats.cpp
)
target_include_directories(tuner_optimizers PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                           $<INSTALL_INTERFACE:include/pendulum_tuner>)
target_compile_options(tuner_optimizers INTERFACE -ffp-contract=off)  # as tuner_core
target_link_libraries(tuner_optimizers
  PUBLIC fmt::fmt
  PRIVATE NLopt::nlopt Pagmo::pagmo Eigen3::Eigen nlohmann_json::nlohmann_json)

# Sanitizer builds: Eigen stops trusting glibc's malloc alignment when it sees AddressSanitizer
# (Eigen/src/Core/util/Memory.h, __SANITIZE_ADDRESS__) and then allocates with its hand-made
# aligned malloc. pagmo's Eigen matrices (cmaes keeps some) are then allocated in code inlined
# here and freed inside Debian's libpagmo, built without ASan, with plain free: a bad free
# (seen in CI: pagmo::cmaes::evolve). glibc's and ASan's malloc both return 16-byte aligned
# blocks on 64-bit Linux, which is all this file's Eigen needs (no -mavx flags here), so this
# one file tells Eigen so and both sides agree again.
if(TUNER_SANITIZE MATCHES "address")
  set_source_files_properties(pagmo_optimizer.cpp PROPERTIES
    COMPILE_DEFINITIONS EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
