#pragma once
// pagmo2's single-objective, box-constrained algorithms behind the Optimizer interface
// ("pagmo:cmaes", "pagmo:de", ...). pagmo itself is in a plug-in (tuner_pagmo.so,
// optimizers/pagmo_plugin.hpp), loaded by the first PagmoOptimizer made: a program that makes
// none never loads libpagmo. The names and their checks need no plug-in.
#include "optimizers/optimizer.hpp"
#include "optimizers/pagmo_plugin.hpp"

namespace opt {

struct PagmoOptions {
    std::string algorithm = "cmaes";         // pagmo's short name (see pagmo_algorithms())
    std::optional<std::size_t> population;   // --swarm; default: the algorithm's own
    std::uint64_t default_max_evals = 3000;  // same as the paper's PSO budget
};

// How a pagmo algorithm is driven, evolve() call by evolve() call:
// - generational methods (cmaes, xnes, de, sade, de1220, sga) evolve one generation per call,
//   keeping their state between calls (pagmo's `memory`); each generation's points are known
//   before any of them is evaluated, so a dry run of the generation on copies of the algorithm
//   and population collects them, the session evaluates them as one batch (the cost engine's
//   SIMD kernel on all cores), and the real generation is answered from that batch;
// - pso_gen runs whole and hands each swarm to the session through a pagmo bfe;
// - the others (pso, gwo, bee_colony, sa, compass_search) update one individual after another,
//   each depending on the one before: they run whole, one evaluation per history row.
// Every method restarts (fresh population, new seed) when pagmo ends before the budget does, so
// each spends its whole budget unless a stopping rule fires; the session's rules (cap, time
// limit, target, cancel) are checked before every batch, and a stop ends pagmo through an
// exception of this adapter's own.
class PagmoOptimizer final : public Optimizer {
  public:
    // Throws AlgorithmError for a name or population pagmo would refuse, PluginError
    // (optimizers/pagmo_loader.hpp) when the plug-in cannot be loaded.
    explicit PagmoOptimizer(PagmoOptions options);
    std::string name() const override { return "pagmo:" + options_.algorithm; }
    std::uint64_t default_max_evals(std::size_t) const override {
        return options_.default_max_evals;
    }
    void run(Session& session) const override;
    // The population (swarm) size used on a problem of this dimension.
    std::size_t population_size(std::size_t dimension) const;

  private:
    PagmoOptions options_;
    const pagmo_plugin::Api* plugin_ = nullptr;
};

// The names this build offers ("pagmo:cmaes", ...) with a one-line description.
std::vector<AlgorithmInfo> pagmo_algorithms();

}  // namespace opt
