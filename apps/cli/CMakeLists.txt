# One option set per program, so each links only what its own flags need.
add_library(tuner_cli_simulate STATIC simulate_options.cpp)
target_link_libraries(tuner_cli_simulate PUBLIC tuner_app_common)

add_library(tuner_cli_tuner STATIC tuner_options.cpp)
target_link_libraries(tuner_cli_tuner PUBLIC tuner_tuning tuner_reproduce)

add_library(tuner_cli_compare STATIC compare_options.cpp)
target_link_libraries(tuner_cli_compare PUBLIC tuner_suite)
