#include "optimizers/pagmo_optimizer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <stdexcept>

#include "optimizers/pagmo_loader.hpp"
#include "optimizers/pagmo_plugin.hpp"

// pagmo itself is in the plug-in (plugin/pagmo_single.cpp, optimizers/pagmo_plugin.hpp): this
// file holds what needs no pagmo (the names, populations, checks) and the session's table.

namespace opt {

namespace {

// How the adapter drives an algorithm (see the header).
using Drive = pagmo_plugin::Drive;

struct AlgoSpec {
    const char* name;
    const char* summary;
    Drive drive;
    std::size_t min_population;
    // The default population for dimension d.
    std::size_t (*default_population)(std::size_t d);
};

std::size_t cma_lambda(std::size_t d) {  // 4 + floor(3 ln d), at least pagmo's minimum of 5
    return std::max<std::size_t>(
        5, 4 + static_cast<std::size_t>(std::floor(3.0 * std::log(static_cast<double>(d)))));
}
std::size_t twenty(std::size_t) { return 20; }
std::size_t thirty(std::size_t) { return 30; }
std::size_t one(std::size_t) { return 1; }

const std::vector<AlgoSpec>& specs() {
    static const std::vector<AlgoSpec> s = {
        {"cmaes", "pagmo's CMA-ES (lambda = 4 + 3 ln d, sigma0 = 0.5 of the box, bounds forced)",
         Drive::generational, 5, cma_lambda},
        {"xnes", "pagmo's exponential natural evolution strategy (population as CMA-ES)",
         Drive::generational, 5, cma_lambda},
        {"de", "pagmo's differential evolution, DE/rand/1/exp, F = 0.8, CR = 0.9, 20 individuals",
         Drive::generational, 5, twenty},
        {"sade", "pagmo's self-adaptive DE (jDE, variant rand/1/exp), 20 individuals",
         Drive::generational, 7, twenty},
        {"de1220", "pagmo's DE with self-adapted variant, F and CR (pagmo's 1220), 20 individuals",
         Drive::generational, 7, twenty},
        {"sga",
         "pagmo's simple genetic algorithm (exponential crossover, polynomial mutation, "
         "tournament), 30 individuals",
         Drive::generational, 2, thirty},
        {"pso_gen",
         "pagmo's generational PSO (Clerc's constriction, ring topology), 30 particles, each swarm "
         "one batch",
         Drive::whole_batched, 1, thirty},
        {"pso",
         "pagmo's PSO (Clerc's constriction, ring topology), 30 particles updated one after "
         "another",
         Drive::whole_sequential, 1, thirty},
        {"gwo", "pagmo's grey wolf optimizer, 20 wolves (a falls from 2 to 0 over the budget)",
         Drive::whole_sequential, 3, twenty},
        {"bee_colony", "pagmo's artificial bee colony (limit 20), 20 food sources",
         Drive::whole_sequential, 2, twenty},
        {"sa",
         "pagmo's simulated annealing (Corana's, Ts = 10 to Tf = 0.1, the schedule spread over the "
         "budget), one point",
         Drive::whole_sequential, 1, one},
        {"compass_search",
         "pagmo's compass search (start range 0.1 of the box, stop 0.01, halving), one point",
         Drive::whole_sequential, 1, one},
    };
    return s;
}

const AlgoSpec* find_spec(const std::string& name) {
    for (const auto& s : specs())
        if (name == s.name) return &s;
    return nullptr;
}

}  // namespace

std::vector<AlgorithmInfo> pagmo_algorithms() {
    std::vector<AlgorithmInfo> out;
    for (const auto& s : specs()) out.push_back({std::string("pagmo:") + s.name, s.summary});
    return out;
}

PagmoOptimizer::PagmoOptimizer(PagmoOptions options) : options_(std::move(options)) {
    const AlgoSpec* spec = find_spec(options_.algorithm);
    if (!spec)
        throw AlgorithmError(fmt::format(
            "unknown pagmo algorithm '{}' (tuner --list-algos lists them)", options_.algorithm));
    if (options_.population && *options_.population < spec->min_population)
        throw AlgorithmError(fmt::format("--swarm: pagmo:{} needs at least {} individuals, got {}",
                                         spec->name, spec->min_population, *options_.population));
    plugin_ = &pagmo_plugin_api(name());  // pagmo is loaded here, by the first pagmo optimiser
}

std::size_t PagmoOptimizer::population_size(std::size_t dimension) const {
    const AlgoSpec* spec = find_spec(options_.algorithm);
    return options_.population.value_or(spec->default_population(dimension));
}

void PagmoOptimizer::run(Session& session) const {
    const AlgoSpec& spec = *find_spec(options_.algorithm);
    const auto& problem = session.problem();
    const std::size_t dim = session.dimension();

    struct Host {
        Session* session;
        std::exception_ptr failure;  // the objective's exception, rethrown after pagmo unwound
    } state{&session, nullptr};
    pagmo_plugin::SingleHost host;
    host.self = &state;
    host.evaluate = [](void* self, const double* x, std::size_t count, double* f) {
        auto& h = *static_cast<Host*>(self);
        try {
            return h.session->evaluate(std::span(x, count * h.session->dimension()),
                                       std::span(f, count));
        } catch (...) {
            h.failure = std::current_exception();
            return SIZE_MAX;
        }
    };
    host.should_stop = [](void* self) { return static_cast<Host*>(self)->session->should_stop(); };
    host.remaining = [](void* self) { return static_cast<Host*>(self)->session->remaining(); };

    const pagmo_plugin::SingleRun run{spec.name,
                                      spec.drive,
                                      population_size(dim),
                                      dim,
                                      problem.lower.data(),
                                      problem.upper.data(),
                                      session.x0() ? session.x0()->data() : nullptr,
                                      session.seed()};
    char message[512] = "";
    const int rc = plugin_->run_single(&run, &host, message, sizeof message);
    if (rc == pagmo_plugin::host_threw && state.failure) std::rethrow_exception(state.failure);
    if (rc != pagmo_plugin::done) throw std::runtime_error(message);
}

}  // namespace opt
