add_library(tuner_app_common STATIC app_common.cpp)
target_include_directories(tuner_app_common PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(tuner_app_common PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(tuner_app_common PUBLIC tuner_core CLI11::CLI11 nlohmann_json::nlohmann_json
                      spdlog::spdlog fmt::fmt)

add_executable(simulate simulate.cpp)
target_link_libraries(simulate PRIVATE tuner_suite)

add_library(tuner_tuning STATIC tuning.cpp)
target_link_libraries(tuner_tuning PUBLIC tuner_app_common tuner_optimizers)

# The tuning service (`tuner serve`, `tuner submit/status/fetch`): cpp-httplib (Debian's
# libcpp-httplib-dev, a compiled library found through pkg-config) and SQLite.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(SQLite3 REQUIRED)
add_library(tuner_serve STATIC serve.cpp serve_store.cpp serve_cli.cpp)
target_link_libraries(tuner_serve PUBLIC tuner_tuning PkgConfig::CPP_HTTPLIB SQLite::SQLite3 Threads::Threads)

add_executable(tuner tuner.cpp)
target_link_libraries(tuner PRIVATE tuner_suite tuner_serve)

add_library(tuner_suite STATIC suite.cpp gnuplot.cpp reproduce.cpp mpi_support.cpp cli_options.cpp)
target_link_libraries(tuner_suite PUBLIC tuner_tuning)
# -DWITH_MPI=ON: apps/mpi_support.cpp talks MPI; otherwise it is the one-process stand-in.
if(WITH_MPI)
  target_link_libraries(tuner_suite PUBLIC MPI::MPI_CXX)
  target_compile_definitions(tuner_suite PUBLIC TUNER_WITH_MPI=1)
endif()

add_executable(compare compare.cpp)
target_link_libraries(compare PRIVATE tuner_suite)
