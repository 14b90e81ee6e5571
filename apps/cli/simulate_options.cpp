#include "apps/cli/simulate_options.hpp"

#include "apps/common/app_common.hpp"

namespace pendulum::app {

void add_simulate_options(CLI::App& app, SimulateOptions& o) {
    if (o.scenario_path.empty()) o.scenario_path = "paper-nominal";
    // Required, but checked after parsing: CLI11 checks requirements before unknown flags, and a
    // typo (--controler) deserves its own message.
    app.add_option("--controller", o.controller,
                   controller_names_text() + " (required; see --list-controllers)");
    app.add_option(
        "--gains", o.gains,
        "comma-separated gains in docs/model.md §3.8 order, e.g. 6.8089,4.9999,3.7992 (required)");
    app.add_option("--scenario", o.scenario_path,
                   "a shipped scenario's name (e.g. hardware-robust) or a scenario JSON file")
        ->capture_default_str();
    app.add_flag("--json", o.json, "print one JSON object (docs/cli.md §2)");
    app.add_option("--trajectory", o.trajectory_path,
                   "write the nominal plant's trajectory as CSV (t,theta,omega,theta_ref,error,u, "
                   "the controller's own signals, phi; theta_meas,omega_meas with a sensor)");
    app.add_option("--plot", o.plot_path,
                   "draw the rollout as FILE.png (gnuplot): θ with θd, the error, u (zoomed on "
                   "the end when it chatters), φ̂ against φ for astsmc; one trace per plant "
                   "variant; the data (FILE_nominal.csv, FILE_plantK.csv) and FILE.gp beside it");
    app.add_flag("--list-controllers", o.list_controllers,
                 "list the controllers, their gains and default boxes, and exit");
    add_log_level(app, o.log_level);
    reject_empty_values(app);
}

SimulateInputs parse_simulate_flags(const CLI::App& app, const SimulateOptions& o) {
    if (o.controller.empty())
        throw UsageError("--controller", "is required (" + controller_names_text() + ")");
    if (o.gains.empty())
        throw UsageError("--gains", "is required, e.g. --gains 6.8089,4.9999,3.7992");
    if (app.count("--trajectory") && o.trajectory_path.empty())
        throw UsageError("--trajectory", "empty path");
    if (app.count("--plot") && o.plot_path.empty()) throw UsageError("--plot", "empty path");
    if (!o.plot_path.empty() &&
        (o.plot_path.size() < 5 || o.plot_path.substr(o.plot_path.size() - 4) != ".png"))
        throw UsageError("--plot", o.plot_path + ": must name a .png file");
    SimulateInputs in;
    in.controller = parse_controller_flag("--controller", o.controller);
    in.gains = parse_gains_flag("--gains", o.gains, in.controller);
    return in;
}

void check_simulate_outputs(const SimulateOptions& o) {
    if (!o.trajectory_path.empty()) check_output_flag("--trajectory", o.trajectory_path);
    if (!o.plot_path.empty()) check_output_flag("--plot", o.plot_path);
}

}  // namespace pendulum::app
