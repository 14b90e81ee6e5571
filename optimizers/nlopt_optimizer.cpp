#include "optimizers/nlopt_optimizer.hpp"

#include <fmt/format.h>

#include <cmath>
#include <exception>
#include <nlopt.hpp>

#include "optimizers/rng.hpp"

namespace opt {

namespace {

// Derivative-free and bound-respecting: GN_* and LN_*, except the constraint drivers (AUGLAG),
// LN_NEWUOA (unconstrained: it evaluates outside the box; LN_NEWUOA_BOUND is the bounded one) and
// GN_AGS (this NLopt build rejects it with "invalid argument" for any problem).
bool usable(const std::string& name) {
    if (name.rfind("GN_", 0) != 0 && name.rfind("LN_", 0) != 0) return false;
    if (name == "LN_NEWUOA" || name == "GN_AGS") return false;
    return name.find("AUGLAG") == std::string::npos;
}

std::optional<nlopt::algorithm> lookup(const std::string& name) {
    for (int a = 0; a < nlopt::NUM_ALGORITHMS; ++a) {
        const auto alg = static_cast<nlopt_algorithm>(a);
        if (const char* s = nlopt_algorithm_to_string(alg); s && name == s)
            return static_cast<nlopt::algorithm>(a);
    }
    return std::nullopt;
}

}  // namespace

std::vector<AlgorithmInfo> nlopt_algorithms() {
    std::vector<AlgorithmInfo> out;
    for (int a = 0; a < nlopt::NUM_ALGORITHMS; ++a) {
        const auto alg = static_cast<nlopt_algorithm>(a);
        const char* s = nlopt_algorithm_to_string(alg);
        if (!s || !usable(s)) continue;
        out.push_back({std::string("nlopt:") + s, nlopt_algorithm_name(alg)});
    }
    return out;
}

NloptOptimizer::NloptOptimizer(NloptOptions options) : options_(std::move(options)) {
    const auto alg = lookup(options_.algorithm);
    if (!alg || !usable(options_.algorithm))
        throw AlgorithmError(fmt::format(
            "unknown or unsupported NLopt algorithm '{}' (tuner --list-algos lists them)",
            options_.algorithm));
    algorithm_ = static_cast<int>(*alg);
    local_ = options_.algorithm.rfind("LN_", 0) == 0;
    needs_local_ = options_.algorithm.find("MLSL") != std::string::npos;
    const auto local = lookup(options_.local_algorithm);
    if (!local || options_.local_algorithm.rfind("LN_", 0) != 0 ||
        !usable(options_.local_algorithm))
        throw AlgorithmError(fmt::format("'{}' is not a derivative-free local NLopt method",
                                         options_.local_algorithm));
    local_algorithm_ = static_cast<int>(*local);
    if (!(options_.initial_step_fraction > 0))
        throw AlgorithmError("initial step fraction must be > 0");
}

std::string NloptOptimizer::name() const {
    std::string n = "nlopt:" + options_.algorithm;
    if (needs_local_) n += "+" + options_.local_algorithm;
    return n;
}

void NloptOptimizer::run(Session& session) const {
    const auto& problem = session.problem();
    const std::size_t dim = session.dimension();
    std::vector<double> step(dim);
    for (std::size_t j = 0; j < dim; ++j)
        step[j] = options_.initial_step_fraction * (problem.upper[j] - problem.lower[j]);
    Rng restarts(session.seed() ^ 0x9E3779B97F4A7C15ULL);

    for (std::uint64_t run = 0;; ++run) {
        if (session.should_stop()) return;
        const std::uint64_t remaining = session.remaining();
        nlopt::opt o(static_cast<nlopt::algorithm>(algorithm_), static_cast<unsigned>(dim));
        o.set_lower_bounds(problem.lower);
        o.set_upper_bounds(problem.upper);
        // NLopt counts too, but the session is the authority: it never evaluates past the cap.
        o.set_maxeval(static_cast<int>(std::min<std::uint64_t>(remaining, 1u << 30)));
        if (local_) {
            o.set_initial_step(step);
            o.set_xtol_rel(options_.xtol_rel);
            o.set_ftol_rel(options_.ftol_rel);
        }
        if (needs_local_) {
            nlopt::opt local(static_cast<nlopt::algorithm>(local_algorithm_),
                             static_cast<unsigned>(dim));
            local.set_xtol_rel(1e-6);
            local.set_ftol_rel(1e-8);
            local.set_initial_step(step);
            o.set_local_optimizer(local);
        }

        std::vector<double> x(dim);
        if (run == 0 && session.x0()) {
            x = *session.x0();
            for (std::size_t j = 0; j < dim; ++j)
                x[j] = std::clamp(x[j], problem.lower[j], problem.upper[j]);
        } else if (run == 0) {
            for (std::size_t j = 0; j < dim; ++j)
                x[j] = 0.5 * (problem.lower[j] + problem.upper[j]);
        } else {
            for (std::size_t j = 0; j < dim; ++j)
                x[j] = restarts.uniform(problem.lower[j], problem.upper[j]);
        }

        std::exception_ptr failure;
        double last = 0;
        auto objective = [&](const std::vector<double>& point) -> double {
            if (failure) return last;
            // LN_PRAXIS can propose NaN coordinates (its arithmetic on NLopt's HUGE_VAL for
            // out-of-box points); such a point is answered with the penalty, not evaluated.
            for (double xi : point)
                if (!std::isfinite(xi)) return problem.non_finite_value;
            try {
                const double f = session.evaluate_one(point);
                if (std::isnan(f)) {  // the session stopped: budget, time, target, cancel
                    o.force_stop();
                    return last;
                }
                last = f;  // finite: the session replaced any non-finite value
                return f;
            } catch (...) {
                failure = std::current_exception();
                o.force_stop();
                return last;
            }
        };
        using Objective = decltype(objective);
        o.set_min_objective(
            [](unsigned n, const double* xs, double*, void* data) -> double {
                return (*static_cast<Objective*>(data))(std::vector<double>(xs, xs + n));
            },
            &objective);

        // NLopt's generator is per thread: seed it here, with a stream per (seed, restart) pair
        // (seed + restart would make seed s, restart r repeat seed s + 1, restart r − 1).
        nlopt::srand(
            static_cast<unsigned long>(Rng(session.seed() * 0x100000001B3ULL + run).next()));
        const std::uint64_t before = session.evaluations();
        double fmin = 0;
        try {
            o.optimize(x, fmin);
        } catch (const nlopt::forced_stop&) {
        } catch (const nlopt::roundoff_limited&) {
        } catch (const std::exception& e) {
            if (!failure)
                throw std::runtime_error(fmt::format("NLopt {} failed: {}", name(), e.what()));
        }
        if (failure) std::rethrow_exception(failure);
        if (!local_) return;                          // a global method spends its budget once
        if (session.evaluations() == before) return;  // nothing more to learn
    }
}

}  // namespace opt
