#include "optimizers/optimizer.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace opt {

std::string_view stop_reason_name(StopReason r) {
    switch (r) {
        case StopReason::max_evals:
            return "max_evals";
        case StopReason::time_limit:
            return "time_limit";
        case StopReason::target:
            return "target";
        case StopReason::converged:
            return "converged";
        case StopReason::interrupted:
            return "interrupted";
    }
    return "?";
}

void Problem::validate() const {
    if (lower.empty()) throw std::invalid_argument("problem: dimension 0");
    if (upper.size() != lower.size())
        throw std::invalid_argument(
            fmt::format("problem: {} lower and {} upper bounds", lower.size(), upper.size()));
    if (!names.empty() && names.size() != lower.size())
        throw std::invalid_argument(
            fmt::format("problem: {} names for {} variables", names.size(), lower.size()));
    for (std::size_t i = 0; i < lower.size(); ++i) {
        if (!std::isfinite(lower[i]) || !std::isfinite(upper[i]) || !(lower[i] < upper[i]))
            throw std::invalid_argument(fmt::format(
                "problem: bounds of variable {} must be finite with lower < upper, got [{}, {}]",
                i + 1, lower[i], upper[i]));
    }
    if (!objective) throw std::invalid_argument("problem: no objective");
    if (!std::isfinite(non_finite_value))
        throw std::invalid_argument(
            "problem: non_finite_value must be finite (it replaces NaN and inf)");
}

Session::Session(const Problem& problem, const RunOptions& options, std::uint64_t max_evals)
    : problem_(problem),
      options_(options),
      max_evals_(max_evals),
      x0_(options.x0),
      start_s_(now_s()) {}

double Session::now_s() const {
    if (options_.clock) return options_.clock();
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

double Session::elapsed_s() const { return now_s() - start_s_; }

std::uint64_t Session::remaining() const {
    std::uint64_t cap = max_evals_;
    if (stage_cap_) cap = std::min(cap, *stage_cap_);
    return evaluations_ >= cap ? 0 : cap - evaluations_;
}

bool Session::should_stop() {
    if (stop_) return true;
    // A run that reached its target or spent its whole budget says so even if a cancel arrived
    // after its last evaluation (a Ctrl-C while the result is reported): it was not interrupted.
    if (options_.budget.target && has_best() && best_cost_ <= *options_.budget.target) {
        stop_ = StopReason::target;
    } else if (evaluations_ >= max_evals_) {
        stop_ = StopReason::max_evals;
    } else if (options_.cancel && options_.cancel->load(std::memory_order_relaxed)) {
        stop_ = StopReason::interrupted;
    } else if (options_.budget.time_limit_s && elapsed_s() >= *options_.budget.time_limit_s) {
        stop_ = StopReason::time_limit;
    }
    return stop_.has_value() || remaining() == 0;
}

std::size_t Session::evaluate(std::span<const double> x, std::span<double> f) {
    return evaluate(x, f, {});
}

std::size_t Session::evaluate(std::span<const double> x, std::span<double> f,
                              std::span<const double> thresholds) {
    const std::size_t dim = dimension();
    if (!thresholds.empty() && thresholds.size() != f.size())
        throw std::invalid_argument(
            fmt::format("session: {} thresholds for {} points", thresholds.size(), f.size()));
    if (x.size() != f.size() * dim)
        throw std::invalid_argument(
            fmt::format("session: {} values for {} points", x.size(), f.size()));
    if (should_stop()) return 0;
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(f.size(), remaining()));
    if (n == 0) return 0;
    // No point leaves the box, whatever the algorithm proposed: every coordinate is clamped onto
    // [lower, upper] here, the one place every backend's evaluations pass through, so the cost
    // reported is the cost of a point inside the box and the best point is that clamped point.
    // (A NaN coordinate stays NaN: the objective penalises it.)
    clamped_.assign(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(n * dim));
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < dim; ++j) {
            double& v = clamped_[i * dim + j];
            if (v < problem_.lower[j])
                v = problem_.lower[j];
            else if (v > problem_.upper[j])
                v = problem_.upper[j];
        }
    x = std::span<const double>(clamped_);
    const bool bounded = !thresholds.empty() && options_.early_stop && problem_.bounded_objective;
    try {
        if (problem_.memoize)
            evaluate_memoized(x, bounded ? thresholds.first(n) : std::span<const double>(),
                              f.first(n), bounded);
        else if (bounded)
            problem_.bounded_objective(x, thresholds.first(n), f.first(n));
        else
            problem_.objective(x, f.first(n));
    } catch (const EvaluationCancelled&) {
        stop_ = StopReason::interrupted;  // the batch is abandoned: nothing of it is counted
        return 0;
    }
    const std::uint64_t first = evaluations_ + 1;
    evaluations_ += n;
    for (std::size_t i = 0; i < n; ++i) {
        if (bounded && f[i] == kAbandoned) {  // ≥ its threshold: not a cost, never the best
            ++abandoned_;
            continue;
        }
        if (!std::isfinite(f[i])) f[i] = problem_.non_finite_value;
        if (options_.record_evaluations) evaluation_costs_.push_back(f[i]);
        last_cost_ = f[i];
        // strict <: among equal costs the earliest evaluation stays best (index order)
        if (!has_best() || f[i] < best_cost_) {
            best_cost_ = f[i];
            improvements_.push_back({first + i, f[i]});
            best_x_.assign(x.begin() + static_cast<std::ptrdiff_t>(i * dim),
                           x.begin() + static_cast<std::ptrdiff_t>((i + 1) * dim));
        }
    }
    history_.push_back({history_.size() + 1, evaluations_, elapsed_s(), best_cost_, best_x_});
    if (options_.observer) options_.observer(history_.back());
    return n;
}

std::size_t Session::BitsHash::operator()(const std::vector<std::uint64_t>& v) const noexcept {
    std::uint64_t h = 0x9e3779b97f4a7c15ULL;
    for (std::uint64_t w : v) {
        h ^= w + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
        h *= 0xff51afd7ed558ccdULL;
    }
    return static_cast<std::size_t>(h ^ (h >> 33));
}

// Problem::memoize: the distinct points of the batch not met before go to the objective once
// each, in their order of first appearance; every other row takes its point's value. A point
// asked for twice in one batch with thresholds is asked with the larger one: if that abandons
// it, its value is ≥ both. Only exact values are kept (an abandoned one proves only a bound).
void Session::evaluate_memoized(std::span<const double> x, std::span<const double> thresholds,
                                std::span<double> f, bool bounded) {
    const std::size_t dim = dimension(), n = f.size();
    std::vector<std::vector<std::uint64_t>> keys(n, std::vector<std::uint64_t>(dim));
    for (std::size_t i = 0; i < n; ++i)
        std::memcpy(keys[i].data(), x.data() + i * dim, dim * sizeof(double));
    std::vector<std::size_t> source(n);  // the row whose evaluation answers row i
    std::vector<std::size_t> fresh;      // rows to evaluate
    std::unordered_map<std::vector<std::uint64_t>, std::size_t, BitsHash> in_batch;
    for (std::size_t i = 0; i < n; ++i) {
        if (const auto m = memo_.find(keys[i]); m != memo_.end()) {
            f[i] = m->second;
            source[i] = n;  // answered by the memo
            continue;
        }
        const auto [it, first] = in_batch.emplace(keys[i], i);
        source[i] = it->second;
        if (first) fresh.push_back(i);
    }
    if (!fresh.empty()) {
        std::vector<double> xs, ts, fs(fresh.size());
        xs.reserve(fresh.size() * dim);
        for (std::size_t i : fresh)
            xs.insert(xs.end(), x.begin() + static_cast<std::ptrdiff_t>(i * dim),
                      x.begin() + static_cast<std::ptrdiff_t>((i + 1) * dim));
        if (bounded) {
            std::vector<double> largest(n, -std::numeric_limits<double>::infinity());
            for (std::size_t i = 0; i < n; ++i)
                if (source[i] < n) largest[source[i]] = std::max(largest[source[i]], thresholds[i]);
            for (std::size_t i : fresh) ts.push_back(largest[i]);
            problem_.bounded_objective(xs, ts, fs);
        } else {
            problem_.objective(xs, fs);
        }
        for (std::size_t k = 0; k < fresh.size(); ++k) {
            f[fresh[k]] = fs[k];
            if (!(bounded && fs[k] == kAbandoned) && memo_.size() < kMemoLimit)
                memo_.emplace(keys[fresh[k]], fs[k]);
        }
        for (std::size_t i = 0; i < n; ++i)
            if (source[i] < n && source[i] != i) f[i] = f[source[i]];
    }
    reused_ += n - fresh.size();
}

double Session::evaluate_one(std::span<const double> x) {
    double f = std::nan("");
    return evaluate(x, std::span(&f, 1)) == 1 ? f : std::nan("");
}

Result Session::finish(std::string algorithm) {
    Result r;
    r.algorithm = std::move(algorithm);
    r.best_x = best_x_;
    r.best_cost = best_cost_;
    r.evaluations = evaluations_;
    r.abandoned = abandoned_;
    r.reused = reused_;
    r.wall_time_s = elapsed_s();
    should_stop();  // settle a rule that fired on the last evaluation (target, max_evals)
    r.stop_reason = stop_.value_or(StopReason::converged);
    r.history = std::move(history_);
    r.names = problem_.names;
    r.improvements = std::move(improvements_);
    r.last_cost = last_cost_;
    r.evaluation_costs = std::move(evaluation_costs_);
    return r;
}

Result Optimizer::minimize(const Problem& problem, const RunOptions& options) const {
    problem.validate();
    if (options.budget.max_evals && *options.budget.max_evals == 0)
        throw AlgorithmError("max_evals must be at least 1");
    if (options.budget.time_limit_s && !(*options.budget.time_limit_s > 0))
        throw AlgorithmError("time_limit must be > 0");
    if (options.budget.target && !std::isfinite(*options.budget.target))
        throw AlgorithmError("target must be finite");
    if (options.x0 && options.x0->size() != problem.dimension())
        throw AlgorithmError("x0 has the wrong dimension");
    Session session(problem, options,
                    options.budget.max_evals.value_or(default_max_evals(problem.dimension())));
    run(session);
    return session.finish(name());
}

namespace {
std::string point_by_name(const std::vector<double>& x, const std::vector<std::string>& names) {
    std::string out;
    for (std::size_t i = 0; i < x.size(); ++i)
        out += fmt::format("{}{}={:.6g}", i ? " " : "",
                           i < names.size() ? names[i] : fmt::format("x{}", i + 1), x[i]);
    return out;
}
}  // namespace

std::string Result::brief_report() const {
    return fmt::format(
        "{}: best cost {:.8g} at [{}] after {} evaluations in {:.3f} s (stopped: {})", algorithm,
        best_cost, point_by_name(best_x, names), evaluations, wall_time_s,
        stop_reason_name(stop_reason));
}

std::string Result::full_report() const {
    std::string out = brief_report() + "\n";
    out += fmt::format("  history rows {}\n", history.size());
    // Milestones: the evaluations at which best cost first fell within 10%, 1%, 0.1% of the final.
    for (double rel : {0.1, 0.01, 0.001}) {
        for (const auto& row : history) {
            if (row.best_cost <= best_cost + rel * std::abs(best_cost)) {
                out +=
                    fmt::format("  within {:>5.1f}% of final after {:>6} evaluations ({:.3f} s)\n",
                                rel * 100, row.evaluations, row.wall_time_s);
                break;
            }
        }
    }
    return out;
}

}  // namespace opt
