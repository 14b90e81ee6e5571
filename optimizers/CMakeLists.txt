add_library(tuner_optimizers
  optimizer.cpp
  pso.cpp
  nlopt_optimizer.cpp
  pagmo_optimizer.cpp
  pagmo_loader.cpp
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
  PRIVATE NLopt::nlopt Eigen3::Eigen nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
# pagmo is not linked here: it is loaded from the plug-in (plugin/CMakeLists.txt) by the first
# pagmo:NAME optimiser. Where the loader looks (optimizers/pagmo_loader.hpp), and the build id
# both sides must share.
set_source_files_properties(pagmo_loader.cpp PROPERTIES COMPILE_DEFINITIONS
  "TUNER_PLUGIN_BUILD_ID=\"${TUNER_PLUGIN_BUILD_ID}\";TUNER_PLUGIN_REL_DIR=\"${TUNER_PLUGIN_REL_DIR}\";TUNER_PLUGIN_BUILD_DIR=\"${TUNER_PLUGIN_BUILD_DIR}\";TUNER_PLUGIN_INSTALL_DIR=\"${TUNER_PLUGIN_INSTALL_DIR}\"")

