#include "apps/pareto/pareto.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <stdexcept>

#include "core/simulator.hpp"
#include "optimizers/pagmo_loader.hpp"
#include "optimizers/rng.hpp"

namespace pendulum::pareto {

namespace {

// The host's side of the search (the plug-in's side: plugin/pagmo_pareto.cpp): the engine, the
// metrics and the archive of every point evaluated so far.
struct Context {
    CostEngine* engine = nullptr;
    std::array<Metric, 2> metrics{};
    std::size_t dim = 0;
    std::vector<ParetoPoint> archive;
    std::uint64_t penalised = 0;
    std::exception_ptr failure;  // an exception of the engine, rethrown after the plug-in returned

    // Evaluates `n` points into out (two objectives each); each point also goes to the archive,
    // in batch order. Throws BatchCancelled.
    void evaluate(const double* xs, std::size_t n, double* out) {
        const auto f = evaluate_objectives(*engine, metrics, std::span(xs, n * dim), n);
        for (std::size_t i = 0; i < n; ++i) {
            out[2 * i] = f[i][0];
            out[2 * i + 1] = f[i][1];
            if (f[i][0] == kPenalty) {
                ++penalised;
                continue;
            }
            const double* row = xs + i * dim;
            add_to_archive(archive, {std::vector<double>(row, row + dim), f[i]});
        }
    }
};

// ParetoHost::before_generation's reasons.
enum Stop : int { go_on = 0, signal = 1, time_limit = 2 };

}  // namespace

bool known_algorithm(const std::string& algo) { return algo == "nsga2" || algo == "moead"; }

std::string population_problem(const std::string& algo, std::size_t population) {
    if (algo == "nsga2" && (population < 8 || population % 4 != 0))
        return fmt::format("nsga2 needs a multiple of 4, at least 8, got {}", population);
    if (algo == "moead" && population < 3)
        return fmt::format("moead needs at least 3, got {}", population);
    return "";
}

bool dominates(const std::array<double, 2>& a, const std::array<double, 2>& b) {
    return a[0] <= b[0] && a[1] <= b[1] && (a[0] < b[0] || a[1] < b[1]);
}

void add_to_archive(std::vector<ParetoPoint>& archive, ParetoPoint p) {
    for (const auto& q : archive)
        if (dominates(q.f, p.f) || q.f == p.f) return;
    std::erase_if(archive, [&](const ParetoPoint& q) { return dominates(p.f, q.f); });
    archive.push_back(std::move(p));
}

std::optional<std::size_t> knee_index(const std::vector<ParetoPoint>& front) {
    if (front.empty()) return std::nullopt;
    if (front.size() <= 2) return 0;
    const double x0 = front.front().f[0], x1 = front.back().f[0];
    const double y0 = front.back().f[1], y1 = front.front().f[1];
    std::size_t best = 0;
    double best_d = -HUGE_VAL;
    for (std::size_t i = 0; i < front.size(); ++i) {
        const double x = (front[i].f[0] - x0) / (x1 - x0);
        const double y = (front[i].f[1] - y0) / (y1 - y0);
        const double d = 1.0 - x - y;
        if (d > best_d) {
            best_d = d;
            best = i;
        }
    }
    return best;
}

std::vector<std::array<double, 2>> evaluate_objectives(CostEngine& engine,
                                                       const std::array<Metric, 2>& metrics,
                                                       std::span<const double> gains,
                                                       std::size_t count) {
    const MetricMask wanted = metric_bit(metrics[0]) | metric_bit(metrics[1]);
    const auto results = engine.rollout_batch_metrics(gains, count, wanted);
    const std::size_t plants = engine.plants();
    std::vector<std::array<double, 2>> out(count);
    std::vector<std::optional<double>> per_plant(plants);
    for (std::size_t i = 0; i < count; ++i) {
        bool penalised = false;
        for (std::size_t m = 0; m < 2 && !penalised; ++m) {
            for (std::size_t p = 0; p < plants; ++p) {
                const RolloutResult& r = results[i * plants + p];
                per_plant[p] = r.diverged ? std::nullopt : r.metrics.get(metrics[m]);
            }
            const auto v = aggregate_costs(engine.scenario(), per_plant);
            if (!v || !std::isfinite(*v))
                penalised = true;
            else
                out[i][m] = *v;
        }
        if (penalised) out[i] = {kPenalty, kPenalty};
    }
    return out;
}

ParetoResult run_pareto(const ParetoRequest& req, const std::atomic<bool>* cancel) {
    if (!known_algorithm(req.algo))
        throw std::invalid_argument(fmt::format("unknown algorithm '{}'", req.algo));
    if (const auto why = population_problem(req.algo, req.population); !why.empty())
        throw std::invalid_argument(why);
    // pagmo's part of the search is in the plug-in: loaded here, before any work (a missing
    // plug-in is one line, exit 1).
    const opt::pagmo_plugin::Api& plugin = opt::pagmo_plugin_api("tuner pareto");
    const auto start = std::chrono::steady_clock::now();
    const auto elapsed = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    CostEngine engine(req.scenario, req.controller, req.threads);
    engine.set_cancel(cancel);
    const std::size_t dim = engine.dimension();
    if (req.lower.size() != dim || req.upper.size() != dim)
        throw std::invalid_argument("pareto: bounds of the wrong dimension");

    Context ctx;
    ctx.engine = &engine;
    ctx.metrics = req.metrics;
    ctx.dim = dim;

    ParetoResult res;
    res.stopped = "generations";
    const auto finish = [&] {
        res.front = ctx.archive;
        std::sort(res.front.begin(), res.front.end(),
                  [](const ParetoPoint& a, const ParetoPoint& b) { return a.f[0] < b.f[0]; });
        res.knee = knee_index(res.front);
        res.evaluations = engine.evaluations();
        res.penalised = ctx.penalised;
        res.wall_time_s = elapsed();
        return res;
    };

    // The initial population: uniform in the box, one batch.
    opt::Rng points(req.seed ^ 0xD1B54A32D192ED03ULL);
    std::vector<double> x(req.population * dim);
    for (std::size_t i = 0; i < req.population; ++i)
        for (std::size_t j = 0; j < dim; ++j)
            x[i * dim + j] = points.uniform(req.lower[j], req.upper[j]);
    const auto seed = static_cast<unsigned>(opt::Rng(req.seed * 0x100000001B3ULL).next() >> 32);
    std::vector<double> f(2 * req.population);
    try {
        ctx.evaluate(x.data(), req.population, f.data());
    } catch (const BatchCancelled&) {
        res.stopped = "signal";
        return finish();
    }

    struct Host {
        Context* ctx;
        const std::atomic<bool>* cancel;
        std::optional<double> time_limit_s;
        std::chrono::steady_clock::time_point start;
    } host_state{&ctx, cancel, req.time_limit_s, start};
    opt::pagmo_plugin::ParetoHost host;
    host.self = &host_state;
    host.evaluate = [](void* self, const double* xs, std::size_t n, double* out) -> int {
        auto& h = *static_cast<Host*>(self);
        try {
            h.ctx->evaluate(xs, n, out);
            return 0;
        } catch (const BatchCancelled&) {
            return 1;
        } catch (...) {
            h.ctx->failure = std::current_exception();
            return 2;
        }
    };
    host.before_generation = [](void* self, std::uint64_t) -> int {
        auto& h = *static_cast<Host*>(self);
        if (h.cancel && h.cancel->load(std::memory_order_relaxed)) return Stop::signal;
        const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - h.start;
        if (h.time_limit_s && elapsed.count() >= *h.time_limit_s) return Stop::time_limit;
        return Stop::go_on;
    };
    const opt::pagmo_plugin::ParetoRun run{req.algo.c_str(), req.population,   dim,
                                           req.lower.data(), req.upper.data(), x.data(),
                                           f.data(),         req.generations,  seed};
    opt::pagmo_plugin::ParetoOutcome outcome{};
    char message[512] = "";
    const int rc = plugin.run_pareto(&run, &host, &outcome, message, sizeof message);
    if (rc == opt::pagmo_plugin::host_threw && ctx.failure) std::rethrow_exception(ctx.failure);
    if (rc != opt::pagmo_plugin::done) throw std::runtime_error(message);
    res.generations = outcome.generations;
    if (outcome.stopped == Stop::time_limit)
        res.stopped = "time limit";
    else if (outcome.stopped != Stop::go_on)
        res.stopped = "signal";
    return finish();
}

}  // namespace pendulum::pareto
