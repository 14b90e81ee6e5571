// The plug-in's half of `tuner pareto` (apps/pareto/pareto.cpp holds the rest): pagmo's NSGA-II
// or MOEA/D evolving the population the host evaluated, each batch of offspring evaluated by the
// host (its cost engine and archive) through the ParetoHost table.
#include <fmt/format.h>

#include <algorithm>
#include <exception>
#include <memory>
#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/moead.hpp>
#include <pagmo/algorithms/nsga2.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/threading.hpp>
#include <pagmo/types.hpp>
#include <stdexcept>

#include "optimizers/pagmo_plugin.hpp"
#include "plugin/plugin_util.hpp"

namespace tuner_pagmo {

namespace {

using opt::pagmo_plugin::ParetoHost;
using pagmo::vector_double;

// Thrown from inside pagmo when a batch was cancelled or the host threw: unwinds evolve().
struct StopRun {};

struct Context {
    const ParetoHost* host = nullptr;
    std::size_t dim = 0;
    bool host_threw = false;

    vector_double evaluate(const vector_double& xs) {
        const std::size_t n = xs.size() / dim;
        vector_double out(2 * n);
        const int rc = host->evaluate(host->self, xs.data(), n, out.data());
        if (rc == 2) host_threw = true;
        if (rc != 0) throw StopRun{};
        return out;
    }
};

// The two-objective problem pagmo sees; copies share one Context. Not thread-safe: pagmo never
// calls it from several threads (the engine is what runs in parallel).
class MetricsProblem {
  public:
    MetricsProblem() = default;
    MetricsProblem(std::shared_ptr<Context> ctx, vector_double lb, vector_double ub)
        : ctx_(std::move(ctx)), lb_(std::move(lb)), ub_(std::move(ub)) {}

    vector_double fitness(const vector_double& x) const { return context().evaluate(x); }
    vector_double batch_fitness(const vector_double& xs) const { return context().evaluate(xs); }
    bool has_batch_fitness() const { return true; }
    vector_double::size_type get_nobj() const { return 2; }
    std::pair<vector_double, vector_double> get_bounds() const { return {lb_, ub_}; }
    pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::none; }
    std::string get_name() const { return "pendulum-tuner metrics"; }

  private:
    Context& context() const {
        if (!ctx_) throw std::logic_error("pareto: a problem without a context");
        return *ctx_;
    }
    std::shared_ptr<Context> ctx_;
    vector_double lb_, ub_;
};

// NSGA-II's batch evaluator: each generation's offspring go to the engine as one batch.
struct MetricsBfe {
    vector_double operator()(const pagmo::problem& p, const vector_double& xs) const {
        const auto* udp = p.extract<MetricsProblem>();
        if (!udp) throw std::logic_error("pareto: bfe on a foreign problem");
        return udp->batch_fitness(xs);
    }
    pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::none; }
    std::string get_name() const { return "pendulum-tuner metrics bfe"; }
};

// MOEA/D's neighbourhood: pagmo's default of 20, fewer for a small population.
std::size_t moead_neighbours(std::size_t population) {
    return std::min<std::size_t>(20, population - 1);
}

pagmo::algorithm make_algorithm(const std::string& algo, std::size_t population, unsigned seed) {
    pagmo::algorithm a;
    if (algo == "nsga2") {
        // pagmo's defaults: crossover 0.95 (SBX, eta 10), mutation 0.01 (polynomial, eta 50).
        pagmo::nsga2 n(1u, 0.95, 10., 0.01, 50., seed);
        n.set_bfe(pagmo::bfe{MetricsBfe{}});
        a = pagmo::algorithm{n};
    } else if (algo == "moead") {
        // pagmo's defaults: grid weights, Tchebycheff decomposition, DE CR 1, F 0.5.
        a = pagmo::algorithm{pagmo::moead(1u, "grid", "tchebycheff", moead_neighbours(population),
                                          1.0, 0.5, 20., 0.9, 2u, true, seed)};
    } else {
        throw std::invalid_argument(fmt::format("unknown algorithm '{}'", algo));
    }
    a.set_verbosity(0);
    return a;
}

}  // namespace

int run_pareto(const opt::pagmo_plugin::ParetoRun* r, const ParetoHost* host,
               opt::pagmo_plugin::ParetoOutcome* outcome, char* message, std::size_t message_size) {
    auto ctx = std::make_shared<Context>();
    ctx->host = host;
    ctx->dim = r->dim;
    *outcome = {0, 0};
    try {
        const std::size_t dim = r->dim;
        const pagmo::problem prob{MetricsProblem(ctx, vector_double(r->lower, r->lower + dim),
                                                 vector_double(r->upper, r->upper + dim))};
        pagmo::population pop(prob, 0u, r->seed);
        for (std::size_t i = 0; i < r->population; ++i)
            pop.push_back(vector_double(r->x + i * dim, r->x + (i + 1) * dim),
                          vector_double{r->f[2 * i], r->f[2 * i + 1]});
        pagmo::algorithm algo = make_algorithm(r->algorithm, r->population, r->seed);
        for (std::uint64_t g = 0; g < r->generations; ++g) {
            if (const int why = host->before_generation(host->self, g)) {
                outcome->stopped = why;
                break;
            }
            try {
                pop = algo.evolve(pop);
            } catch (const StopRun&) {
                if (ctx->host_threw) return opt::pagmo_plugin::host_threw;
                outcome->stopped = -1;
                break;
            }
            outcome->generations = g + 1;
        }
        return opt::pagmo_plugin::done;
    } catch (const std::exception& e) {
        if (ctx->host_threw) return opt::pagmo_plugin::host_threw;
        copy_message(e.what(), message, message_size);
    } catch (...) {
        if (ctx->host_threw) return opt::pagmo_plugin::host_threw;
        copy_message("pareto plug-in: an unknown exception", message, message_size);
    }
    return opt::pagmo_plugin::failed;
}

}  // namespace tuner_pagmo
