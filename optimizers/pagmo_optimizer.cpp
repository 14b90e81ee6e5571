#include "optimizers/pagmo_optimizer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <map>
#include <memory>
#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/bee_colony.hpp>
#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/algorithms/compass_search.hpp>
#include <pagmo/algorithms/de.hpp>
#include <pagmo/algorithms/de1220.hpp>
#include <pagmo/algorithms/gwo.hpp>
#include <pagmo/algorithms/pso.hpp>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/algorithms/sade.hpp>
#include <pagmo/algorithms/sga.hpp>
#include <pagmo/algorithms/simulated_annealing.hpp>
#include <pagmo/algorithms/xnes.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/threading.hpp>
#include <pagmo/types.hpp>

#include "optimizers/rng.hpp"

namespace opt {

namespace {

using pagmo::vector_double;

// How the adapter drives an algorithm (see the header).
enum class Drive { generational, whole_batched, whole_sequential };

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

// Thrown from inside pagmo when the session says stop (or a batch was cut by the cap): unwinds
// evolve(), and is caught by the adapter only.
struct StopRun {};

// What the pagmo problem's copies share: the session and the speculation state of the current
// generation.
struct Context {
    Session* session = nullptr;
    std::size_t dim = 0;
    enum class Mode { live, record, replay } mode = Mode::live;
    std::vector<double> recorded;  // record: the points the dry run asked for, row-major
    std::map<std::vector<std::uint64_t>, double> answers;  // replay: point bits -> value

    static std::vector<std::uint64_t> key(const double* x, std::size_t n) {
        std::vector<std::uint64_t> k(n);
        for (std::size_t j = 0; j < n; ++j) k[j] = std::bit_cast<std::uint64_t>(x[j]);
        return k;
    }

    std::exception_ptr failure;  // the objective's own exception, rethrown after pagmo unwound

    // Evaluates a batch through the session; throws StopRun unless all of it was evaluated.
    void evaluate(std::span<const double> x, std::span<double> f) {
        std::size_t n = 0;
        try {
            n = session->evaluate(x, f);
        } catch (...) {
            failure = std::current_exception();
            throw StopRun{};
        }
        if (n != f.size()) throw StopRun{};
    }

    double fitness(const vector_double& x) {
        switch (mode) {
            case Mode::record:
                recorded.insert(recorded.end(), x.begin(), x.end());
                return 0.0;  // a stand-in: the dry run's own values are thrown away
            case Mode::replay:
                if (auto it = answers.find(key(x.data(), x.size())); it != answers.end())
                    return it->second;
                break;  // not in the batch: evaluate it on its own
            case Mode::live:
                break;
        }
        double f = 0;
        evaluate(x, std::span(&f, 1));
        return f;
    }
};

// The user-defined problem pagmo sees. Default- and copy-constructible as pagmo requires; the
// copies share one Context. Not thread-safe (the session is not), so pagmo never calls it from
// several threads.
class SessionProblem {
  public:
    SessionProblem() = default;
    SessionProblem(std::shared_ptr<Context> ctx, vector_double lb, vector_double ub)
        : ctx_(std::move(ctx)), lb_(std::move(lb)), ub_(std::move(ub)) {}

    vector_double fitness(const vector_double& x) const { return {context().fitness(x)}; }
    vector_double batch_fitness(const vector_double& xs) const {
        Context& c = context();
        vector_double f(xs.size() / c.dim);
        if (c.mode == Context::Mode::live) {
            c.evaluate(xs, f);
        } else {  // during a dry run or a replay, point by point
            for (std::size_t i = 0; i < f.size(); ++i)
                f[i] = c.fitness(
                    vector_double(xs.begin() + static_cast<std::ptrdiff_t>(i * c.dim),
                                  xs.begin() + static_cast<std::ptrdiff_t>((i + 1) * c.dim)));
        }
        return f;
    }
    bool has_batch_fitness() const { return true; }
    std::pair<vector_double, vector_double> get_bounds() const { return {lb_, ub_}; }
    pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::none; }
    std::string get_name() const { return "pendulum-tuner session"; }

  private:
    Context& context() const {
        if (!ctx_) throw std::logic_error("pagmo adapter: a problem without a session");
        return *ctx_;
    }
    std::shared_ptr<Context> ctx_;
    vector_double lb_, ub_;
};

// The batch fitness evaluator handed to algorithms that take one (pso_gen): the whole swarm
// goes to the session as one batch.
struct SessionBfe {
    vector_double operator()(const pagmo::problem& p, const vector_double& xs) const {
        const auto* udp = p.extract<SessionProblem>();
        if (!udp) throw std::logic_error("pagmo adapter: bfe on a foreign problem");
        return udp->batch_fitness(xs);
    }
    pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::none; }
    std::string get_name() const { return "pendulum-tuner session bfe"; }
};

unsigned capped(std::uint64_t v) {
    return static_cast<unsigned>(std::clamp<std::uint64_t>(v, 1, 1u << 30));
}

std::uint64_t div_up(std::uint64_t a, std::uint64_t b) { return a / b + (a % b != 0); }

// The pagmo algorithm for one start, with its seed; `remaining` is the budget after the initial
// population, for the methods whose schedule is spread over the run.
pagmo::algorithm make_algorithm(const AlgoSpec& spec, unsigned seed, std::size_t np,
                                std::size_t dim, std::uint64_t remaining) {
    const std::string n = spec.name;
    pagmo::algorithm a;
    if (n == "cmaes") {
        // memory: the state survives evolve() calls, one per generation; force_bounds: no
        // point outside the box (the session would clamp it anyway).
        a = pagmo::algorithm{
            pagmo::cmaes(1, -1, -1, -1, -1, 0.5, 1e-6, 1e-6, /*memory=*/true, true, seed)};
    } else if (n == "xnes") {
        a = pagmo::algorithm{pagmo::xnes(1, -1, -1, -1, -1, 1e-6, 1e-6, true, true, seed)};
    } else if (n == "de") {
        a = pagmo::algorithm{pagmo::de(1, 0.8, 0.9, 2, 1e-6, 1e-6, seed)};
    } else if (n == "sade") {
        a = pagmo::algorithm{pagmo::sade(1, 2, 1, 1e-6, 1e-6, true, seed)};
    } else if (n == "de1220") {
        a = pagmo::algorithm{pagmo::de1220(1, pagmo::de1220_statics<void>::allowed_variants, 1,
                                           1e-6, 1e-6, true, seed)};
    } else if (n == "sga") {
        a = pagmo::algorithm{
            pagmo::sga(1, .90, 1., .02, 1., 2, "exponential", "polynomial", "tournament", seed)};
    } else if (n == "pso_gen") {
        pagmo::pso_gen p(capped(div_up(remaining, np)), 0.7298, 2.05, 2.05, 0.5, 5, 2, 4, false,
                         seed);
        p.set_bfe(pagmo::bfe{SessionBfe{}});
        a = pagmo::algorithm{p};
    } else if (n == "pso") {
        a = pagmo::algorithm{pagmo::pso(capped(div_up(remaining, np)), 0.7298, 2.05, 2.05, 0.5, 5,
                                        2, 4, false, seed)};
    } else if (n == "gwo") {
        a = pagmo::algorithm{pagmo::gwo(capped(div_up(remaining, np)), seed)};
    } else if (n == "bee_colony") {
        // A generation: np employed bees, np onlookers, at most one scout.
        a = pagmo::algorithm{pagmo::bee_colony(capped(div_up(remaining, 2 * np + 1)), 20, seed)};
    } else if (n == "sa") {
        // n_T_adj temperature steps of bin_size · dim evaluations each (n_range_adj = 1).
        const std::uint64_t per_step = 20 * static_cast<std::uint64_t>(dim);
        a = pagmo::algorithm{pagmo::simulated_annealing(
            10., .1, capped(div_up(remaining, per_step)), 1, 20, 1., seed)};
    } else if (n == "compass_search") {
        a = pagmo::algorithm{pagmo::compass_search(capped(remaining), .1, .01, .5)};
    } else {
        throw AlgorithmError(fmt::format("pagmo adapter: no algorithm '{}'", n));
    }
    a.set_verbosity(0);  // pagmo prints nothing (cmaes and others print with verbosity > 0)
    return a;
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
}

std::size_t PagmoOptimizer::population_size(std::size_t dimension) const {
    const AlgoSpec* spec = find_spec(options_.algorithm);
    return options_.population.value_or(spec->default_population(dimension));
}

void PagmoOptimizer::run(Session& session) const {
    const AlgoSpec& spec = *find_spec(options_.algorithm);
    const auto& problem = session.problem();
    const std::size_t dim = session.dimension();
    const std::size_t np = population_size(dim);

    auto ctx = std::make_shared<Context>();
    ctx->session = &session;
    ctx->dim = dim;
    const pagmo::problem prob{SessionProblem(ctx, problem.lower, problem.upper)};
    Rng points(session.seed() ^ 0xD1B54A32D192ED03ULL);  // initial populations, all starts

    for (std::uint64_t start = 0;; ++start) {
        if (session.should_stop()) return;
        // A fresh population: uniform in the box (RunOptions::x0 or a previous stage's best
        // replaces the first individual of the first start), evaluated as one batch.
        std::vector<double> x(np * dim);
        for (std::size_t i = 0; i < np; ++i)
            for (std::size_t j = 0; j < dim; ++j)
                x[i * dim + j] = points.uniform(problem.lower[j], problem.upper[j]);
        if (start == 0 && session.x0())
            for (std::size_t j = 0; j < dim; ++j)
                x[j] = std::clamp((*session.x0())[j], problem.lower[j], problem.upper[j]);
        std::vector<double> f(np);
        ctx->mode = Context::Mode::live;
        const std::size_t done = session.evaluate(x, f);
        if (done < np) return;  // the budget or a stopping rule ended the run
        const auto seed = static_cast<unsigned>(
            Rng(session.seed() * 0x100000001B3ULL + start + 0x5851F42D4C957F2DULL).next() >> 32);
        pagmo::population pop(prob, 0u, seed);
        for (std::size_t i = 0; i < np; ++i)
            pop.push_back(vector_double(x.begin() + static_cast<std::ptrdiff_t>(i * dim),
                                        x.begin() + static_cast<std::ptrdiff_t>((i + 1) * dim)),
                          vector_double{f[i]});
        pagmo::algorithm algo = make_algorithm(spec, seed, np, dim, session.remaining());

        try {
            if (spec.drive != Drive::generational) {
                ctx->mode = Context::Mode::live;
                algo.evolve(pop);  // ends when pagmo's schedule does, or by StopRun
                continue;          // budget left: a new start
            }
            for (;;) {
                if (session.should_stop()) return;
                // Dry run of the next generation on copies (same random state): the points
                // it asks for are the real generation's, so they are evaluated as one batch.
                ctx->mode = Context::Mode::record;
                ctx->recorded.clear();
                bool dry_run_failed = false;
                try {
                    pagmo::algorithm dry_algo = algo;
                    dry_algo.evolve(pagmo::population(pop));
                } catch (const std::exception&) {
                    dry_run_failed = true;  // the real generation, run live, will say why
                }
                const std::size_t n = ctx->recorded.size() / dim;
                if (n == 0 && !dry_run_failed) break;  // pagmo's own rule (xtol, ftol) ended it
                ctx->answers.clear();
                if (!dry_run_failed) {
                    std::vector<double> values(n);
                    ctx->mode = Context::Mode::live;
                    std::size_t evaluated = 0;
                    try {
                        evaluated = session.evaluate(ctx->recorded, values);
                    } catch (...) {
                        ctx->failure = std::current_exception();
                        throw StopRun{};
                    }
                    for (std::size_t i = 0; i < evaluated; ++i)
                        ctx->answers.emplace(Context::key(ctx->recorded.data() + i * dim, dim),
                                             values[i]);
                    if (evaluated < n) return;  // the cap or a rule cut the batch
                }
                // The real generation, answered from the batch (a point it did not hold would
                // be evaluated on its own).
                ctx->mode = Context::Mode::replay;
                pop = algo.evolve(pop);
            }
        } catch (const StopRun&) {
            if (ctx->failure) std::rethrow_exception(ctx->failure);
            return;
        } catch (const std::exception& e) {
            throw std::runtime_error(fmt::format("pagmo:{} failed: {}", spec.name, e.what()));
        }
    }
}

}  // namespace opt
