add_library(tuner_reproduce STATIC reproduce.cpp)
target_link_libraries(tuner_reproduce PUBLIC tuner_suite PRIVATE tuner_plot)
