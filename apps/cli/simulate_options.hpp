#pragma once
// The option set of `simulate`, declared once.
// The program and the command-line fuzzer (tests/fuzz/fuzz_cli.cpp) parse with these same
// declarations and run the same checks after parsing, so what the fuzzer explores is what users
// type.
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "core/controller.hpp"

namespace pendulum::app {
struct SimulateOptions {
    std::string controller, gains, scenario_path, trajectory_path, plot_path, log_level = "warn";
    bool json = false, list_controllers = false;
};
void add_simulate_options(CLI::App& app, SimulateOptions& o);

struct SimulateInputs {
    ControllerKind controller;
    std::vector<double> gains;
};
// The checks after parsing, in simulate's order, except loading the scenario (the caller's,
// between the gains and the trajectory path).
SimulateInputs parse_simulate_flags(const CLI::App& app, const SimulateOptions& o);
void check_simulate_outputs(const SimulateOptions& o);

}  // namespace pendulum::app
