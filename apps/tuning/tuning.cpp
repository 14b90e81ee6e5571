#include "apps/tuning/tuning.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "apps/common/app_common.hpp"
#include "apps/common/job_fields.hpp"
#include "core/errors.hpp"
#include "optimizers/rng.hpp"

namespace pendulum::app {

namespace {

// The two checks of a box entry, shared by both forms; a problem goes to `fail`, which throws.
template <class Fail>
std::size_t gain_index(const ControllerInfo& info, const std::string& name, const Fail& fail) {
    const auto at = std::find(info.gain_names.begin(), info.gain_names.end(), name);
    if (at == info.gain_names.end())
        fail(fmt::format("'{}' is not a gain of {} ({})", name, info.name,
                         fmt::join(info.gain_names, ",")));
    return static_cast<std::size_t>(at - info.gain_names.begin());
}

template <class Fail>
void check_range(const std::string& name, double lo, double hi, const std::string& given,
                 const Fail& fail) {
    if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
        fail(fmt::format("{}: need finite lower < upper, got {}", name, given));
    // -1e308:1e308 is finite at both ends, but its width overflows and so would the search
    if (!std::isfinite(hi - lo))
        fail(fmt::format("{}: the width upper - lower of {} is not finite", name, given));
}

}  // namespace

std::vector<BoundsItem> parse_bounds_text(const std::string& flag, const std::string& text) {
    std::vector<BoundsItem> items;
    if (text.empty()) return items;
    const auto fail = [&](const std::string& problem) { throw UsageError(flag, problem); };
    std::size_t pos = 0;
    while (pos <= text.size()) {
        const std::size_t comma = std::min(text.find(',', pos), text.size());
        const std::string item = text.substr(pos, comma - pos);
        const auto eq = item.find('='), colon = item.find(':');
        if (eq == std::string::npos || colon == std::string::npos || colon < eq)
            fail(fmt::format("'{}' is not NAME=LO:HI", item));
        BoundsItem b;
        b.name = item.substr(0, eq);
        if (text.find(b.name + "=") != text.rfind(b.name + "="))
            fail(fmt::format("'{}' is given more than once", b.name));
        b.given = "'" + item.substr(eq + 1) + "'";
        const auto lo = parse_number_list(flag, item.substr(eq + 1, colon - eq - 1));
        const auto hi = parse_number_list(flag, item.substr(colon + 1));
        if (lo.size() != 1 || hi.size() != 1)
            fail(fmt::format("{}: need finite lower < upper, got {}", b.name, b.given));
        b.lower = lo[0];
        b.upper = hi[0];
        items.push_back(std::move(b));
        pos = comma + 1;
    }
    return items;
}

nlohmann::ordered_json bounds_text_to_json(const std::string& flag, const std::string& text) {
    auto j = nlohmann::ordered_json::object();
    for (const auto& b : parse_bounds_text(flag, text)) j[b.name] = {b.lower, b.upper};
    return j;
}

void apply_bounds_flag(const std::string& flag, const std::string& text, ControllerKind controller,
                       std::vector<double>& lower, std::vector<double>& upper) {
    const auto& info = controller_info(controller);
    lower = info.lower;
    upper = info.upper;
    const auto fail = [&](const std::string& problem) { throw UsageError(flag, problem); };
    for (const auto& b : parse_bounds_text(flag, text)) {
        const std::size_t index = gain_index(info, b.name, fail);
        check_range(b.name, b.lower, b.upper, b.given, fail);
        lower[index] = b.lower;
        upper[index] = b.upper;
    }
}

void apply_bounds_json(const nlohmann::ordered_json& bounds, const std::string& source,
                       const std::string& path, ControllerKind controller,
                       std::vector<double>& lower, std::vector<double>& upper) {
    const auto& info = controller_info(controller);
    lower = info.lower;
    upper = info.upper;
    if (!bounds.is_object())
        throw InputError(source, path, "must be an object {\"GAIN\": [lower, upper], ...}");
    for (auto it = bounds.begin(); it != bounds.end(); ++it) {
        const std::string field = path + "." + it.key();
        const auto fail = [&](const std::string& problem) {
            throw InputError(source, field, problem);
        };
        const std::size_t index = gain_index(info, it.key(), fail);
        const auto& b = it.value();
        if (!b.is_array() || b.size() != 2 || !b[0].is_number() || !b[1].is_number())
            fail("must be [lower, upper] with lower < upper");
        const double lo = b[0].get<double>(), hi = b[1].get<double>();
        check_range(it.key(), lo, hi, b.dump(), fail);
        lower[index] = lo;
        upper[index] = hi;
    }
}

namespace {

ControllerKind controller_field(const std::string& name) {
    if (name.empty())
        throw FieldError("controller", "is required (" + controller_names_text() + ")");
    try {
        return parse_controller(name, "", "");
    } catch (const InputError& e) {
        throw FieldError("controller", e.what());
    }
}

Scenario scenario_field(const std::string& name_or_path) {
    if (name_or_path.empty()) throw FieldError("scenario", "empty path");
    try {
        return load_scenario(shipped_or_path(Shipped::scenarios, name_or_path));
    } catch (const InputError& e) {
        throw FieldError("scenario", e.what());
    }
}

std::optional<std::uint64_t> positive_field(const char* field, std::optional<std::int64_t> v) {
    if (!v) return std::nullopt;
    if (*v < 1) throw FieldError(field, fmt::format("must be at least 1, got {}", *v));
    return static_cast<std::uint64_t>(*v);
}

}  // namespace

TuneRequest build_tune_request(const TuneFields& f) {
    TuneRequest req;
    req.controller = controller_field(f.controller);
    req.scenario = f.scenario ? *f.scenario : scenario_field(f.scenario_path);
    req.scenario_path = f.scenario ? f.scenario_path : req.scenario.source;  // the file read
    req.algo = f.algo;
    if (f.seed < 0) throw FieldError("seed", fmt::format("must be >= 0, got {}", f.seed));
    if (f.threads < 0 || f.threads > kMaxThreads)
        throw FieldError(
            "threads", fmt::format("must be 0 (all cores) to {}, got {}", kMaxThreads, f.threads));
    const auto max_evals = positive_field("max_evals", f.max_evals);
    const auto swarm = positive_field("swarm", f.swarm);
    // A swarm is held in memory (positions, velocities, bests): cap it well above any real use
    // rather than let a typo exhaust memory and end as std::bad_alloc.
    constexpr std::uint64_t kMaxSwarm = 1'000'000;
    if (swarm && *swarm > kMaxSwarm)
        throw FieldError("swarm", fmt::format("must be at most {}, got {}", kMaxSwarm, *swarm));
    const auto iterations = positive_field("iterations", f.iterations);
    req.seed = static_cast<std::uint64_t>(f.seed);
    req.threads = f.threads;
    req.early_stop = f.early_stop;
    req.reuse = f.reuse;
    if (f.time_limit && !(std::isfinite(*f.time_limit) && *f.time_limit > 0))
        throw FieldError("time_limit", "must be a finite number > 0");
    if (f.target && !std::isfinite(*f.target)) throw FieldError("target", "must be finite");
    req.budget = {max_evals, f.time_limit, f.target};
    req.settings = {swarm, iterations};
    return req;
}

std::unique_ptr<opt::Optimizer> probe_algorithm(const TuneRequest& request) {
    try {
        return opt::make_optimizer(request.algo, request.settings);
    } catch (const opt::AlgorithmError& e) {
        throw FieldError("algo", e.what());
    }
}

opt::Problem make_problem(CostEngine& engine, const std::vector<double>& lower,
                          const std::vector<double>& upper) {
    opt::Problem p;
    p.lower = lower;
    p.upper = upper;
    for (const auto& n : controller_info(engine.controller()).gain_names) p.names.push_back(n);
    p.objective = [&engine](std::span<const double> x, std::span<double> f) {
        try {
            engine.evaluate(x, f);
        } catch (const BatchCancelled&) {
            throw opt::EvaluationCancelled();
        }
    };
    // The same engine with thresholds (early stop): CostEngine::kAbandoned is opt::kAbandoned.
    static_assert(CostEngine::kAbandoned == opt::kAbandoned);
    p.bounded_objective = [&engine](std::span<const double> x, std::span<const double> thresholds,
                                    std::span<double> f) {
        try {
            engine.evaluate(x, thresholds, f);
        } catch (const BatchCancelled&) {
            throw opt::EvaluationCancelled();
        }
    };
    p.non_finite_value = CostEngine::kDivergencePenalty;
    p.memoize = true;  // a rollout's cost is a function of the gains' bits (docs/model.md §9)
    return p;
}

std::vector<FragilityPoint> fragility_curve(CostEngine& engine, const std::vector<double>& gains,
                                            double base, std::span<const double> sizes,
                                            std::uint64_t seed) {
    const std::size_t n = gains.size();
    opt::Rng rng(seed);
    std::vector<double> signs(kFragilityDirections * n);
    for (double& x : signs) x = rng.uniform() < 0.5 ? -1.0 : 1.0;
    std::vector<double> batch;
    batch.reserve(sizes.size() * signs.size());
    for (double size : sizes)
        for (std::size_t k = 0; k < signs.size(); ++k)
            batch.push_back(gains[k % n] * (1 + size * signs[k]));
    const auto costs = engine.evaluate_raw(batch, sizes.size() * kFragilityDirections);
    std::vector<FragilityPoint> out;
    for (std::size_t i = 0; i < sizes.size(); ++i) {
        FragilityPoint p;
        p.size = sizes[i];
        std::vector<double> rel;
        for (int d = 0; d < kFragilityDirections; ++d) {
            const auto& c = costs[i * kFragilityDirections + static_cast<std::size_t>(d)];
            if (!c || !std::isfinite(*c)) {
                ++p.diverged;
                rel.push_back(HUGE_VAL);
            } else {
                rel.push_back(std::abs(*c - base) / std::max(std::abs(base), 1e-300));
            }
        }
        std::sort(rel.begin(), rel.end());
        const std::size_t mid = rel.size() / 2;  // an even count: the mean of the middle two
        const double median = (rel[mid - 1] + rel[mid]) / 2;
        if (std::isfinite(median)) p.median_rel = median;
        if (std::isfinite(rel.back())) p.worst_rel = rel.back();
        out.push_back(p);
    }
    return out;
}

namespace {

// The scenario with dt scaled by `factor` (1/2 or 2) and N by its inverse; a sensor delay keeps
// its time (d·dt seconds). nullopt when N (or the delay) does not divide, or the delay would
// pass the sensor's limit.
std::optional<Scenario> with_dt_scaled(const Scenario& scenario, int num, int den) {
    Scenario s = scenario;
    if ((scenario.steps * den) % num != 0 || (scenario.sensor.delay * den) % num != 0)
        return std::nullopt;
    if (scenario.sensor.delay * den / num > kMaxSensorDelay ||
        scenario.steps * den / num + 1 > kMaxSamples)
        return std::nullopt;
    s.dt = scenario.dt * num / den;
    s.steps = scenario.steps * den / num;
    s.sensor.delay = scenario.sensor.delay * den / num;
    return s;
}

std::string percent(std::optional<double> rel) {
    return rel ? fmt::format("{:.3g} %", 100 * *rel) : std::string("diverges");
}

}  // namespace

std::optional<Sensitivity> cost_sensitivity(const Scenario& scenario, ControllerKind controller,
                                            const std::vector<double>& gains,
                                            const std::atomic<bool>* cancel, std::uint64_t seed,
                                            int threads, double threshold) {
    auto cancelled = [&] { return cancel && cancel->load(std::memory_order_relaxed); };
    Sensitivity s;
    s.threshold = threshold;
    if (cancelled()) return std::nullopt;
    try {
        CostEngine engine(scenario, controller, threads);
        engine.set_cancel(cancel);
        const auto base = engine.evaluate_raw(gains, 1)[0];
        if (!base) return s;
        auto rel = [&](std::optional<double> c) {
            return c ? std::abs(*c - *base) / std::max(std::abs(*base), 1e-300) : HUGE_VAL;
        };
        // ±1e-9 nudges of each gain, one batch.
        std::vector<double> nudged;
        for (std::size_t i = 0; i < gains.size(); ++i)
            for (double factor : {1 + 1e-9, 1 - 1e-9}) {
                auto g = gains;
                g[i] = g[i] == 0 ? 1e-12 : g[i] * factor;
                nudged.insert(nudged.end(), g.begin(), g.end());
            }
        for (const auto& c : engine.evaluate_raw(nudged, 2 * gains.size()))
            s.gain_nudge_rel = std::max(s.gain_nudge_rel, rel(c));
        s.fragility = fragility_curve(engine, gains, *base, kFragilitySizes, seed);
        const auto at_dt = [&](int num, int den) -> std::optional<double> {
            const auto scaled = with_dt_scaled(scenario, num, den);
            if (!scaled) return std::nullopt;
            CostEngine other(*scaled, controller, threads);
            other.set_cancel(cancel);
            const double r = rel(other.evaluate_raw(gains, 1)[0]);
            return std::isfinite(r) ? std::optional<double>(r) : std::nullopt;
        };
        s.half_dt_rel = at_dt(1, 2);
        s.double_dt_possible = with_dt_scaled(scenario, 2, 1).has_value();
        s.double_dt_rel = at_dt(2, 1);
    } catch (const BatchCancelled&) {
        return std::nullopt;
    }
    const FragilityPoint* at_1e3 = nullptr;
    for (const auto& p : s.fragility)
        if (p.size == 1e-3) at_1e3 = &p;
    const bool gains_fragile = at_1e3 && !(at_1e3->worst_rel && *at_1e3->worst_rel <= threshold);
    const bool dt_fragile = !(s.half_dt_rel && *s.half_dt_rel <= threshold);
    s.fragile = gains_fragile || dt_fragile;
    const FragilityPoint* smallest = s.fragility.empty() ? nullptr : &s.fragility.front();
    s.narrow_dip = smallest && !(smallest->median_rel && *smallest->median_rel <= kNarrowDip);
    const std::string worst = at_1e3 ? percent(at_1e3->worst_rel) : std::string("?");
    if (s.fragile)
        s.verdict = fmt::format(
            "FRAGILE: the cost moves by {} under 1e-3 gain perturbations (worst of {}) and by {} "
            "at "
            "dt/2; more than {:g} % {} (docs/optimisation.md §8)",
            worst, kFragilityDirections, percent(s.half_dt_rel), 100 * threshold,
            gains_fragile && dt_fragile ? "in both"
            : gains_fragile             ? "for the gains: the optimum sits on a cusp"
                                        : "at dt/2: the result depends on the sampling");
    else
        s.verdict = fmt::format(
            "robust: the cost moves by at most {} under 1e-3 gain perturbations and by {} at "
            "dt/2 (threshold {:g} %)",
            worst, percent(s.half_dt_rel), 100 * threshold);
    if (s.narrow_dip)
        s.verdict += fmt::format(
            "; but the cost found is a narrow dip: 1e-6 gain perturbations already move it by a "
            "median of {}, so gains set on a rig will not reproduce it that closely",
            percent(smallest->median_rel));
    return s;
}

std::string limits_text(const std::vector<LimitCheck>& checks, const Scenario& scenario) {
    if (checks.empty()) return "";
    const std::size_t plants = std::max<std::size_t>(1, scenario.plant_variants.size());
    std::string out = fmt::format("limits      {} on every simulated plant ({} plant{})\n",
                                  limits_hold(checks) ? "feasible" : "INFEASIBLE", plants,
                                  plants == 1 ? "" : "s");
    for (const auto& c : checks) {
        const std::string plant =
            scenario.plant_variants.empty() ? "nominal" : fmt::format("variant {}", c.plant);
        if (!std::isfinite(c.worst))
            out += fmt::format("            {:<24} <= {:<10g} {} diverges\n",
                               metric_name(c.limit.metric), c.limit.max, plant);
        else
            out += fmt::format("            {:<24} <= {:<10g} worst {:.6g} ({}), margin {:.6g}{}\n",
                               metric_name(c.limit.metric), c.limit.max, c.worst, plant, c.margin,
                               c.margin < 0 ? "  VIOLATED" : "");
    }
    return out;
}

nlohmann::ordered_json limits_json(const std::vector<LimitCheck>& checks) {
    nlohmann::ordered_json j = nlohmann::ordered_json::array();
    for (const auto& c : checks)
        j.push_back({{"metric", metric_name(c.limit.metric)},
                     {"max", c.limit.max},
                     {"worst", std::isfinite(c.worst) ? nlohmann::ordered_json(c.worst)
                                                      : nlohmann::ordered_json(nullptr)},
                     {"plant", c.plant},
                     {"margin", std::isfinite(c.margin) ? nlohmann::ordered_json(c.margin)
                                                        : nlohmann::ordered_json(nullptr)},
                     {"holds", c.margin >= 0}});
    return j;
}

std::string sensitivity_text(const Sensitivity& s) {
    std::string out = fmt::format(
        "sensitivity cost moves by {:.2e} (relative) under 1e-9 gain nudges", s.gain_nudge_rel);
    out += s.half_dt_rel ? fmt::format(", by {:.2e} at dt/2", *s.half_dt_rel)
                         : std::string(", diverges at dt/2");
    if (!s.double_dt_possible)
        out += ", 2*dt not defined (N odd)\n";
    else
        out += s.double_dt_rel ? fmt::format(", by {:.2e} at 2*dt\n", *s.double_dt_rel)
                               : std::string(", diverges at 2*dt\n");
    if (s.gain_nudge_rel > 1e-6)
        out +=
            "            (on a rounding-sensitive ridge: docs/model.md §9.3; changes of the "
            "gains at rounding level move the cost)\n";
    if (!s.fragility.empty()) {
        out += fmt::format(
            "fragility   |dcost|/cost under gain perturbations ({} seeded sign "
            "directions)\n",
            kFragilityDirections);
        out += "            size    ";
        for (const auto& p : s.fragility) out += fmt::format(" {:>9.0e}", p.size);
        out += "\n            median  ";
        const auto cell = [](const std::optional<double>& x) {
            return x ? fmt::format(" {:>9.2e}", *x) : fmt::format(" {:>9}", "diverged");
        };
        for (const auto& p : s.fragility) out += cell(p.median_rel);
        out += "\n            worst   ";
        for (const auto& p : s.fragility) out += cell(p.worst_rel);
        out += "\n";
    }
    if (!s.verdict.empty()) {
        // The narrow-dip remark on a line of its own.
        const auto but = s.verdict.find("; but ");
        out += fmt::format("verdict     {}\n", s.verdict.substr(0, but));
        if (but != std::string::npos)
            out += fmt::format("            {}\n", s.verdict.substr(but + 2));
    }
    return out;
}

nlohmann::ordered_json sensitivity_json(const Sensitivity& s) {
    nlohmann::ordered_json j;
    j["gain_nudge_rel"] = s.gain_nudge_rel;
    j["half_dt_rel"] = optional_number(s.half_dt_rel);
    j["double_dt_rel"] = optional_number(s.double_dt_rel);
    nlohmann::ordered_json f = nlohmann::ordered_json::array();
    for (const auto& p : s.fragility)
        f.push_back({{"size", p.size},
                     {"median_rel", optional_number(p.median_rel)},
                     {"worst_rel", optional_number(p.worst_rel)},
                     {"diverged", p.diverged}});
    j["fragility"] = f;
    j["threshold"] = s.threshold;
    j["fragile"] = s.fragile;
    j["narrow_dip"] = s.narrow_dip;
    j["verdict"] = s.verdict;
    return j;
}

TuneOutcome run_tuning(const TuneRequest& request, const opt::Observer& observer,
                       const std::atomic<bool>* cancel, bool with_sensitivity,
                       const TuningHooks& hooks) {
    const auto& info = controller_info(request.controller);
    const auto optimizer = opt::make_optimizer(request.algo, request.settings);
    CostEngine engine(request.scenario, request.controller, request.threads);
    engine.set_cancel(cancel);  // a cancel stops a long batch between rollouts
    opt::Problem problem = make_problem(engine, request.lower.empty() ? info.lower : request.lower,
                                        request.upper.empty() ? info.upper : request.upper);
    if (hooks.objective) {  // another objective (MPI): exact values only
        problem.objective = hooks.objective(engine);
        problem.bounded_objective = nullptr;
    }
    problem.memoize = request.reuse;
    opt::RunOptions options;
    options.seed = request.seed;
    options.budget = request.budget;
    options.observer = observer;
    options.cancel = cancel;
    // --ioh-all needs every evaluation's exact cost: no early-abandoned rollout then.
    const bool early_stop = request.early_stop && !request.record_evaluations;
    options.early_stop = early_stop;
    engine.set_early_stop(early_stop);
    options.record_evaluations = request.record_evaluations;
    TuneOutcome out{optimizer->minimize(problem, options), {}, std::nullopt, {}, true};
    if (hooks.after_search) hooks.after_search();
    // After the search: the best gains re-simulated (their cost and metrics), then the
    // sensitivity check (docs/optimisation.md §8), which a cancel skips or cuts short (it is then
    // null).
    auto cancelled = [&] { return cancel && cancel->load(std::memory_order_relaxed); };
    if (!out.result.best_x.empty()) {
        out.best = evaluate_scenario(request.scenario, request.controller, out.result.best_x);
        if (!request.scenario.limits.empty()) {
            const auto metrics =
                plant_metrics(request.scenario, request.controller, out.result.best_x);
            out.limits = check_limits(request.scenario, metrics);
            out.feasible = limits_hold(out.limits);
        }
        if (with_sensitivity && out.best.cost && !cancelled())
            out.sensitivity =
                cost_sensitivity(request.scenario, request.controller, out.result.best_x, cancel,
                                 request.seed, request.threads);
    }
    return out;
}

TuningBox tuning_box(const TuneRequest& request) {
    const auto& info = controller_info(request.controller);
    return {request.lower.empty() ? info.lower : request.lower,
            request.upper.empty() ? info.upper : request.upper};
}

namespace {
enum class Side { none, lower, upper };
Side bound_side(double x, double lo, double hi) {
    const double tol = 1e-6 * (hi - lo);
    if (x <= lo + tol) return Side::lower;
    if (x >= hi - tol) return Side::upper;
    return Side::none;
}
}  // namespace

std::vector<std::string> gains_at_bound(const std::vector<std::string>& names,
                                        const std::vector<double>& x, const TuningBox& box) {
    std::vector<std::string> out;
    for (std::size_t i = 0; i < x.size() && i < box.lower.size(); ++i) {
        const Side side = bound_side(x[i], box.lower[i], box.upper[i]);
        if (side == Side::none) continue;
        out.push_back(fmt::format("{}:{}", i < names.size() ? names[i] : fmt::format("x{}", i + 1),
                                  side == Side::lower ? "lower" : "upper"));
    }
    return out;
}

std::string widened_bounds(const std::vector<std::string>& names, const std::vector<double>& x,
                           const TuningBox& box) {
    std::vector<std::string> items;
    for (std::size_t i = 0; i < x.size() && i < box.lower.size() && i < names.size(); ++i) {
        const double lo = box.lower[i], hi = box.upper[i];
        const Side side = bound_side(x[i], lo, hi);
        if (side == Side::upper)
            items.push_back(fmt::format("{}={:g}:{:g}", names[i], lo, hi + (hi - lo)));
        else if (side == Side::lower && lo > 0)
            items.push_back(fmt::format("{}={:g}:{:g}", names[i], lo / 10, hi));
    }
    return fmt::format("{}", fmt::join(items, ","));
}

std::optional<double> nominal_plant_cost(const Scenario& scenario, const TuneOutcome& outcome) {
    if (scenario.plant_variants.empty() || !outcome.best.metrics) return std::nullopt;
    for (const auto& f : scenario.plant_variants)
        if (f.m == 1 && f.d == 1 && f.J == 1 && f.g == 1 && f.C == 1 && f.km == 1)
            return std::nullopt;
    return weighted_cost(scenario, *outcome.best.metrics);
}

nlohmann::ordered_json tune_result_json(const TuneRequest& request, const TuneOutcome& outcome,
                                        const std::optional<std::string>& history_path) {
    const auto& r = outcome.result;
    nlohmann::ordered_json j;
    j["algo"] = r.algorithm;
    j["controller"] = std::string(controller_name(request.controller));
    j["scenario"] = request.scenario.name;
    j["seed"] = request.seed;
    j["best_gains"] = r.best_x;
    // null when nothing was evaluated, or when even the best gains diverge (the optimiser saw the
    // penalty 1e9 there; `simulate` reports null for the same gains, and so does this).
    const bool diverged = !r.best_x.empty() && !outcome.best.cost;
    // Also null when no plant diverged but the cost overflowed (a badly scaled scenario, e.g. a
    // weight of 1e307): the optimiser saw the penalty there, which is no cost of these gains.
    const bool overflowed = outcome.best.cost && !std::isfinite(*outcome.best.cost);
    j["best_cost"] = r.best_x.empty() || diverged || overflowed
                         ? nlohmann::ordered_json(nullptr)
                         : nlohmann::ordered_json(r.best_cost);
    j["evaluations"] = r.evaluations;
    j["abandoned"] = r.abandoned;
    j["reused"] = r.reused;
    j["wall_time_s"] = r.wall_time_s;
    j["stop_reason"] = std::string(opt::stop_reason_name(r.stop_reason));
    j["history"] =
        history_path ? nlohmann::ordered_json(*history_path) : nlohmann::ordered_json(nullptr);
    j["diverged"] = diverged;
    j["gain_names"] = r.names;
    const TuningBox box = tuning_box(request);
    auto box_json = nlohmann::ordered_json::object();
    for (std::size_t i = 0; i < r.names.size() && i < box.lower.size(); ++i)
        box_json[r.names[i]] = {box.lower[i], box.upper[i]};
    j["box"] = box_json;
    j["at_bound"] = gains_at_bound(r.names, r.best_x, box);
    j["metrics"] = outcome.best.metrics ? metrics_json(*outcome.best.metrics)
                                        : nlohmann::ordered_json(nullptr);
    const auto nominal = nominal_plant_cost(request.scenario, outcome);
    j["nominal_cost"] =
        nominal ? nlohmann::ordered_json(*nominal) : nlohmann::ordered_json(nullptr);
    // The scenario's limits on every simulated plant (docs/scenarios.md §2); null without limits.
    j["feasible"] = request.scenario.limits.empty() || r.best_x.empty()
                        ? nlohmann::ordered_json(nullptr)
                        : nlohmann::ordered_json(outcome.feasible);
    j["limits"] = limits_json(outcome.limits);
    if (outcome.sensitivity) {
        j["sensitivity"] = sensitivity_json(*outcome.sensitivity);
    } else {
        j["sensitivity"] = nullptr;
    }
    return j;
}

}  // namespace pendulum::app
