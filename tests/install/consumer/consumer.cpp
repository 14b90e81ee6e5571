// Uses the installed libraries: the cost of the paper's STSMC gains on a scenario file (printed
// as JSON, for the install test to compare with the installed `simulate --json`), and a PSO run
// and pagmo's CMA-ES (through the installed plug-in, found where the package says) on a function
// whose minimum is known. Exit 1 if either misses it.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "core/controller.hpp"
#include "core/cost_engine.hpp"
#include "core/scenario.hpp"
#include "core/version.hpp"
#include "optimizers/optimizer.hpp"
#include "optimizers/pagmo_loader.hpp"

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: consumer SCENARIO.json\n");
        return 2;
    }
    using namespace pendulum;
    CostEngine engine(load_scenario(argv[1]), controller_kind("stsmc"), 1);
    const double cost = engine.evaluate_one(controller_info(controller_kind("stsmc")).paper_gains);

    // (x − 1)² + (y + 2)² on [−5, 5]²: the minimum 0 at (1, −2).
    opt::Problem problem;
    problem.lower = {-5, -5};
    problem.upper = {5, 5};
    problem.names = {"x", "y"};
    problem.objective = [](std::span<const double> x, std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i)
            f[i] = (x[2 * i] - 1) * (x[2 * i] - 1) + (x[2 * i + 1] + 2) * (x[2 * i + 1] + 2);
    };
    opt::RunOptions options;
    options.seed = 3;
    const opt::Result r = opt::make_optimizer("pso:clerc")->minimize(problem, options);
    const bool found = std::abs(r.best_x[0] - 1) < 1e-3 && std::abs(r.best_x[1] + 2) < 1e-3;
    opt::set_pagmo_plugin_path(PAGMO_PLUGIN);
    const opt::Result c = opt::make_optimizer("pagmo:cmaes")->minimize(problem, options);
    const bool cmaes_found = std::abs(c.best_x[0] - 1) < 1e-3 && std::abs(c.best_x[1] + 2) < 1e-3;

    nlohmann::json j;
    j["version"] = kVersion;
    j["cost"] = cost;
    j["pso_found_minimum"] = found;
    j["cmaes_found_minimum"] = cmaes_found;
    j["pagmo_plugin"] = opt::pagmo_plugin_path();
    std::puts(j.dump().c_str());
    return found && cmaes_found ? 0 : 1;
}
