# tuner export and --export-c: a tuned controller as dependency-free C99 for the rig. One generator
# for every law of the registry: c_export.cpp records the law's own text as C.
add_library(tuner_export STATIC c_export.cpp export_cli.cpp)
target_link_libraries(tuner_export PUBLIC tuner_app_common)
