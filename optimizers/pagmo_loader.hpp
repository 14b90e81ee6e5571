#pragma once
// Finding and loading the pagmo2 plug-in (tuner_pagmo.so; its entry point:
// optimizers/pagmo_plugin.hpp). Where it is looked for, in order (README "Installing"):
//   1. $TUNER_PAGMO_PLUGIN, when set: that file only;
//   2. the path given to set_pagmo_plugin_path(), when one was: that file only;
//   3. beside the binary that holds this code (the program, the Python module or a consumer's
//      program, found with dladdr): BINDIR/../lib/pendulum-tuner/ (the relative place of the
//      install, and of the build tree), then the binary's parent folder (the Python module in
//      lib/pendulum-tuner/python/);
//   4. the build tree's lib/pendulum-tuner/, then the install prefix's, as configured.
// The first that exists is loaded (dlopen, once per process, never unloaded) and must come from
// the same build (kAbi and the build id). A refused file is closed again, so a later use tries
// the file anew (a server need not restart once its plug-in is put right).
#include <stdexcept>
#include <string>
#include <vector>

#include "optimizers/pagmo_plugin.hpp"

namespace opt {

// The plug-in is missing, broken or of another build: an install problem, not bad usage, so
// the programs exit 1 with this one line (it names the plug-in's path and dlerror()'s text).
class PluginError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// The plug-in's table, loaded on first use (thread-safe). `user` names what needs it in the
// error ("pagmo:cmaes", "tuner pareto"). Throws PluginError.
const pagmo_plugin::Api& pagmo_plugin_api(const std::string& user);

// The places looked in, in order (as above).
std::vector<std::string> pagmo_plugin_candidates();

// A place of the caller's own (e.g. the CMake package's pendulum_tuner_PAGMO_PLUGIN in a
// consumer project), used unless $TUNER_PAGMO_PLUGIN is set; before the first load.
void set_pagmo_plugin_path(std::string path);

// The file loaded, or "" while none is.
std::string pagmo_plugin_path();

}  // namespace opt
