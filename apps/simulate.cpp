// simulate: one closed-loop rollout of a controller with given gains on a scenario (SPEC §7).
#include <cmath>
#include <cstdio>
#include <fmt/format.h>

#include "apps/app_common.hpp"
#include "core/atomic_file.hpp"
#include "core/errors.hpp"
#include "core/simulator.hpp"

using namespace pendulum;
using namespace pendulum::app;

namespace {

std::string trajectory_csv(const std::vector<TrajectorySample>& samples) {
    std::string out = "t,theta,omega,theta_ref,error,u,s,z,phihat,phi\n";
    out.reserve(samples.size() * 180);
    for (const auto& p : samples)
        out += fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n",
                           p.t, p.theta, p.omega, p.theta_ref, p.error, p.u, p.s, p.z, p.phihat, p.phi);
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"Simulate one controller with given gains on a scenario and report the SPEC metrics."};
    std::string controller_name, gains_text, scenario_path = default_scenario_path(), trajectory_path;
    std::string log_level = "warn";
    bool as_json = false;
    // Required, but checked after parsing: CLI11 checks requirements before unknown flags, and a
    // typo (--controler) deserves its own message.
    app.add_option("--controller", controller_name, "smc, stsmc or astsmc (required)");
    app.add_option("--gains", gains_text, "comma-separated gains in SPEC §2 order, e.g. 6.8089,4.9999,3.7992 (required)");
    app.add_option("--scenario", scenario_path, "scenario JSON file")->capture_default_str();
    app.add_flag("--json", as_json, "print one JSON object (SPEC §7)");
    app.add_option("--trajectory", trajectory_path,
                   "write the nominal plant's trajectory as CSV (t,theta,omega,theta_ref,error,u,s,z,phihat,phi)");
    app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")->capture_default_str();

    init_logging("simulate");
    return run_guarded("simulate", app, argc, argv, [&] {
        set_log_level(log_level);
        if (controller_name.empty()) throw UsageError("--controller", "is required (smc, stsmc or astsmc)");
        if (gains_text.empty()) throw UsageError("--gains", "is required, e.g. --gains 6.8089,4.9999,3.7992");
        if (app.count("--trajectory") && trajectory_path.empty()) throw UsageError("--trajectory", "empty path");
        const ControllerKind controller = parse_controller_flag("--controller", controller_name);
        const std::vector<double> gains = parse_gains_flag("--gains", gains_text, controller);
        const Scenario scenario = load_scenario_flag("--scenario", scenario_path);
        if (!trajectory_path.empty()) {
            try {
                check_writable(trajectory_path);
            } catch (const InputError& e) {
                throw UsageError("--trajectory", e.what());
            }
        }

        const ScenarioEvaluation ev = evaluate_scenario(scenario, controller, gains);

        if (!trajectory_path.empty()) {
            std::vector<TrajectorySample> samples;
            rollout(scenario, controller, gains, scenario.plant, &samples);
            write_file_atomically(trajectory_path, trajectory_csv(samples));
        }

        if (as_json) {
            nlohmann::ordered_json j;
            j["controller"] = std::string(controller_name);
            j["gains"] = gains;
            j["scenario"] = scenario.name;
            j["cost"] = optional_number(ev.cost);
            j["diverged"] = ev.diverged;
            j["metrics"] = ev.metrics ? metrics_json(*ev.metrics) : nlohmann::ordered_json(nullptr);
            std::puts(j.dump(2).c_str());
            return kExitOk;
        }
        std::string out;
        out += fmt::format("scenario    {} ({})\n", scenario.name, scenario_path);
        out += fmt::format("controller  {}  {}\n", controller_name, format_gains(controller, gains));
        out += fmt::format("mode        {}, dt {} s, horizon {} s, {} plant(s)\n", mode_name(scenario.mode),
                           scenario.dt, scenario.horizon,
                           std::max<std::size_t>(1, scenario.plant_variants.size()));
        if (!ev.cost)
            out += "cost        null (a simulated plant diverged)\n";
        else if (!std::isfinite(*ev.cost))
            out += fmt::format("cost        {} without a divergence: the scenario's weights or reference overflow "
                               "double precision\n", *ev.cost);
        else
            out += fmt::format("cost        {:.10g}\n", *ev.cost);
        if (ev.metrics)
            out += "metrics (nominal plant)\n" + metrics_table(*ev.metrics);
        else
            out += "metrics     null (the nominal plant diverged)\n";
        std::fputs(out.c_str(), stdout);
        return kExitOk;
    });
}
