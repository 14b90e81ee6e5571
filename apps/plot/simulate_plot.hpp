#pragma once
// `simulate --plot FILE.png`: one rollout drawn for a reader (docs/cli.md §2): the response θ with
// the reference θd, the error, the control u (and a zoom on the last 50 control periods when u
// chatters there), and φ̂ against φ for a law that estimates the disturbance; with plant variants,
// one trace per variant beside the nominal plant's.
#include <string>
#include <vector>

#include "core/scenario.hpp"
#include "core/simulator.hpp"

namespace pendulum::app {

// Whether u switches in the last second of a trajectory: Δu changes sign in more than a quarter
// of its steps there (a sliding mode's switching, not a slow oscillation).
bool chatters_at_end(const std::vector<TrajectorySample>& samples);

struct SimulationPlot {
    std::vector<std::string> data_files;  // NAME_nominal.csv, then NAME_plantK.csv, K = 1..
    std::string script;                   // NAME.gp
    bool rendered = false;                // NAME.png made (gnuplot present and happy)
};

// Writes the data and the script beside `png_path` (which ends in .png) and runs gnuplot there.
// Throws WriteError naming --plot when a file cannot be written.
SimulationPlot plot_simulation(const std::string& png_path, ControllerKind controller,
                               const Scenario& scenario, const std::vector<double>& gains);

}  // namespace pendulum::app
