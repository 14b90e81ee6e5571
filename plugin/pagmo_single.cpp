// The plug-in's pagmo:NAME optimisers: pagmo's single-objective algorithms driven through the
// host's session table (optimizers/pagmo_plugin.hpp; how each method is driven:
// optimizers/pagmo_optimizer.hpp). Moved here from optimizers/pagmo_optimizer.cpp unchanged in
// what it computes: the same points, seeds and order of evaluations.
#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <exception>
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
#include <span>
#include <stdexcept>
#include <vector>

#include "optimizers/pagmo_plugin.hpp"
#include "optimizers/rng.hpp"
#include "plugin/plugin_util.hpp"

namespace tuner_pagmo {

namespace {

using opt::pagmo_plugin::Drive;
using opt::pagmo_plugin::SingleHost;
using opt::pagmo_plugin::SingleRun;
using pagmo::vector_double;

// Thrown from inside pagmo when the session says stop (or a batch was cut by the cap, or the
// objective threw): unwinds evolve(), and is caught by run_single only.
struct StopRun {};

// The host's session, as the adapter's code calls it.
struct Session {
    const SingleHost* host;
    bool host_threw = false;  // the objective's exception is kept by the host
    // Throws StopRun if the objective threw.
    std::size_t evaluate(std::span<const double> x, std::span<double> f) {
        const std::size_t n = host->evaluate(host->self, x.data(), f.size(), f.data());
        if (n == SIZE_MAX) {
            host_threw = true;
            throw StopRun{};
        }
        return n;
    }
    bool should_stop() const { return host->should_stop(host->self); }
    std::uint64_t remaining() const { return host->remaining(host->self); }
};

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

    // Evaluates a batch through the session; throws StopRun unless all of it was evaluated.
    void evaluate(std::span<const double> x, std::span<double> f) {
        if (session->evaluate(x, f) != f.size()) throw StopRun{};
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
pagmo::algorithm make_algorithm(const std::string& n, unsigned seed, std::size_t np,
                                std::size_t dim, std::uint64_t remaining) {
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
        throw std::invalid_argument(fmt::format("pagmo adapter: no algorithm '{}'", n));
    }
    a.set_verbosity(0);  // pagmo prints nothing (cmaes and others print with verbosity > 0)
    return a;
}

void run(const SingleRun& run, Session& session) {
    const std::string name = run.algorithm;
    const auto drive = static_cast<Drive>(run.drive);
    const std::size_t dim = run.dim;
    const std::size_t np = run.population;
    const vector_double lower(run.lower, run.lower + dim), upper(run.upper, run.upper + dim);

    auto ctx = std::make_shared<Context>();
    ctx->session = &session;
    ctx->dim = dim;
    const pagmo::problem prob{SessionProblem(ctx, lower, upper)};
    opt::Rng points(run.seed ^ 0xD1B54A32D192ED03ULL);  // initial populations, all starts

    for (std::uint64_t start = 0;; ++start) {
        if (session.should_stop()) return;
        // A fresh population: uniform in the box (RunOptions::x0 or a previous stage's best
        // replaces the first individual of the first start), evaluated as one batch.
        std::vector<double> x(np * dim);
        for (std::size_t i = 0; i < np; ++i)
            for (std::size_t j = 0; j < dim; ++j)
                x[i * dim + j] = points.uniform(lower[j], upper[j]);
        if (start == 0 && run.x0)
            for (std::size_t j = 0; j < dim; ++j) x[j] = std::clamp(run.x0[j], lower[j], upper[j]);
        std::vector<double> f(np);
        ctx->mode = Context::Mode::live;
        const std::size_t done = session.evaluate(x, f);
        if (done < np) return;  // the budget or a stopping rule ended the run
        const auto seed = static_cast<unsigned>(
            opt::Rng(run.seed * 0x100000001B3ULL + start + 0x5851F42D4C957F2DULL).next() >> 32);
        pagmo::population pop(prob, 0u, seed);
        for (std::size_t i = 0; i < np; ++i)
            pop.push_back(vector_double(x.begin() + static_cast<std::ptrdiff_t>(i * dim),
                                        x.begin() + static_cast<std::ptrdiff_t>((i + 1) * dim)),
                          vector_double{f[i]});
        pagmo::algorithm algo = make_algorithm(name, seed, np, dim, session.remaining());

        try {
            if (drive != Drive::generational) {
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
                    const std::size_t evaluated = session.evaluate(ctx->recorded, values);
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
            return;
        } catch (const std::exception& e) {
            throw std::runtime_error(fmt::format("pagmo:{} failed: {}", name, e.what()));
        }
    }
}

}  // namespace

int run_single(const SingleRun* r, const SingleHost* host, char* message,
               std::size_t message_size) {
    Session session{host};
    try {
        run(*r, session);
    } catch (const StopRun&) {  // the objective threw outside a generation
    } catch (const std::exception& e) {
        if (session.host_threw) return opt::pagmo_plugin::host_threw;
        copy_message(e.what(), message, message_size);
        return opt::pagmo_plugin::failed;
    } catch (...) {
        if (session.host_threw) return opt::pagmo_plugin::host_threw;
        copy_message("pagmo plug-in: an unknown exception", message, message_size);
        return opt::pagmo_plugin::failed;
    }
    return session.host_threw ? opt::pagmo_plugin::host_threw : opt::pagmo_plugin::done;
}

}  // namespace tuner_pagmo
