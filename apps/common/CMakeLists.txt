add_library(tuner_app_common STATIC app_common.cpp job_fields.cpp)
target_include_directories(tuner_app_common PUBLIC ${PROJECT_SOURCE_DIR})
# Where the shipped data are (app_common.cpp, shipped_dir): the source tree for a program run from
# this build's bin/ folder, else the install's data folder relative to its bin/ folder.
include(GNUInstallDirs)
file(RELATIVE_PATH TUNER_BIN_TO_DATA ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_DATADIR}/pendulum-tuner)
target_compile_definitions(tuner_app_common PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           TUNER_BUILD_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
                           TUNER_BIN_TO_DATA="${TUNER_BIN_TO_DATA}")
target_link_libraries(tuner_app_common PUBLIC tuner_core CLI11::CLI11 nlohmann_json::nlohmann_json
                      spdlog::spdlog fmt::fmt)
