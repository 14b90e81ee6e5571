add_library(tuner_plot STATIC gnuplot.cpp simulate_plot.cpp)
target_include_directories(tuner_plot PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tuner_plot PUBLIC tuner_core tuner_app_common PRIVATE fmt::fmt spdlog::spdlog)
