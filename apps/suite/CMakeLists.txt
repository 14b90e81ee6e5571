add_library(tuner_suite STATIC suite.cpp statistics.cpp)
target_link_libraries(tuner_suite PUBLIC tuner_tuning PRIVATE tuner_plot)
