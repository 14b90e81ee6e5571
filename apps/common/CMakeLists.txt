add_library(tuner_app_common STATIC app_common.cpp)
target_include_directories(tuner_app_common PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(tuner_app_common PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(tuner_app_common PUBLIC tuner_core CLI11::CLI11 nlohmann_json::nlohmann_json
                      spdlog::spdlog fmt::fmt)
