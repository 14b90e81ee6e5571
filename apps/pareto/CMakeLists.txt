add_library(tuner_pareto STATIC pareto.cpp pareto_cli.cpp)
# pagmo's NSGA-II and MOEA/D are in the plug-in (plugin/pagmo_pareto.cpp), loaded by run_pareto.
target_link_libraries(tuner_pareto PUBLIC tuner_tuning tuner_app_common tuner_core
                      PRIVATE tuner_optimizers tuner_plot nlohmann_json::nlohmann_json)
