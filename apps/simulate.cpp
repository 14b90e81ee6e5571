// simulate: one closed-loop rollout of a controller with given gains on a scenario
// (docs/cli.md §2).
#include <fmt/format.h>

#include <cmath>
#include <cstdio>

#include "apps/cli/simulate_options.hpp"
#include "apps/common/app_common.hpp"
#include "apps/plot/simulate_plot.hpp"
#include "core/atomic_file.hpp"
#include "core/errors.hpp"
#include "core/simulator.hpp"

using namespace pendulum;
using namespace pendulum::app;

int main(int argc, char** argv) {
    CLI::App app{
        "Simulate one controller with given gains on a scenario and report its metrics "
        "(docs/model.md §7)."};
    SimulateOptions o;
    add_simulate_options(app, o);

    init_logging("simulate");
    return run_guarded("simulate", app, argc, argv, [&] {
        set_log_level(o.log_level);
        if (o.list_controllers) {
            std::fputs(controllers_listing().c_str(), stdout);
            return kExitOk;
        }
        const SimulateInputs in = parse_simulate_flags(app, o);
        const ControllerKind controller = in.controller;
        const std::vector<double>& gains = in.gains;
        const Scenario scenario = load_scenario_flag("--scenario", o.scenario_path);
        check_simulate_outputs(o);

        const ScenarioEvaluation ev = evaluate_scenario(scenario, controller, gains);

        // The result is printed first, then the trajectory written (a failed write names the flag
        // and the file, exit 1).
        auto write_trajectory = [&] {
            if (o.trajectory_path.empty() && o.plot_path.empty()) return kExitOk;
            flush_stdout();
            if (!o.trajectory_path.empty()) {
                std::vector<TrajectorySample> samples;
                rollout(scenario, controller, gains, scenario.plant, &samples);
                write_output_flag("--trajectory", o.trajectory_path,
                                  trajectory_csv(controller, scenario, samples));
            }
            if (!o.plot_path.empty() &&
                !plot_simulation(o.plot_path, controller, scenario, gains).rendered)
                throw WriteError("--plot", o.plot_path +
                                               ": not drawn (gnuplot missing or failed); its "
                                               "script and data are beside it");
            return kExitOk;
        };

        if (o.json) {
            nlohmann::ordered_json j;
            j["controller"] = o.controller;
            j["gains"] = gains;
            j["scenario"] = scenario.name;
            j["cost"] = optional_number(ev.cost);
            j["diverged"] = ev.diverged;
            j["metrics"] = ev.metrics ? metrics_json(*ev.metrics) : nlohmann::ordered_json(nullptr);
            std::puts(j.dump(2).c_str());
            return write_trajectory();
        }
        std::string out;
        out += fmt::format("scenario    {} ({})\n", scenario.name, scenario.source);
        out += fmt::format("controller  {}  {}\n", o.controller, format_gains(controller, gains));
        out += fmt::format("mode        {}, dt {} s, horizon {} s, {} plant(s)\n",
                           mode_name(scenario.mode), scenario.dt, scenario.horizon,
                           std::max<std::size_t>(1, scenario.plant_variants.size()));
        if (!ev.cost)
            out += "cost        null (a simulated plant diverged)\n";
        else if (!std::isfinite(*ev.cost))
            out += fmt::format(
                "cost        {} without a divergence: the scenario's weights or reference overflow "
                "double precision\n",
                *ev.cost);
        else
            out += fmt::format("cost        {:.10g}\n", *ev.cost);
        if (ev.metrics)
            out += "metrics (nominal plant)\n" + metrics_table(*ev.metrics);
        else
            out += "metrics     null (the nominal plant diverged)\n";
        std::fputs(out.c_str(), stdout);
        return write_trajectory();
    });
}
