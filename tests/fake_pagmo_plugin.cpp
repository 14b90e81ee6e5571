// A stand-in for the pagmo plug-in, of "another build" (tests/e2e_plugin.cpp): its table has this
// build's interface number but a build id no loader has, so every loader must refuse it.
#include "optimizers/pagmo_plugin.hpp"

extern "C" const opt::pagmo_plugin::Api* tuner_pagmo_plugin() {
    static const opt::pagmo_plugin::Api api = {opt::pagmo_plugin::kAbi, "another-build", nullptr,
                                               nullptr};
    return &api;
}
