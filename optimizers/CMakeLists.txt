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
