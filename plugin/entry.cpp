// The plug-in's one exported symbol: its table (optimizers/pagmo_plugin.hpp).
#include "optimizers/pagmo_plugin.hpp"
#include "plugin/plugin_util.hpp"

#ifndef TUNER_PLUGIN_BUILD_ID
#error "TUNER_PLUGIN_BUILD_ID: set by plugin/CMakeLists.txt"
#endif

extern "C" __attribute__((visibility("default"))) const opt::pagmo_plugin::Api*
tuner_pagmo_plugin() {
    static const opt::pagmo_plugin::Api api = {opt::pagmo_plugin::kAbi, TUNER_PLUGIN_BUILD_ID,
                                               &tuner_pagmo::run_single, &tuner_pagmo::run_pareto};
    return &api;
}
