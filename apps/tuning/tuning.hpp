#pragma once
// The glue between the pendulum (core/) and the optimisers (optimizers/): one tuning request in,
// one result out. Shared by tuner, compare and reproduce.
#include <atomic>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/cost_engine.hpp"
#include "core/simulator.hpp"
#include "optimizers/optimizer.hpp"

namespace pendulum::app {

struct TuneRequest {
    ControllerKind controller = controller_kind("stsmc");
    Scenario scenario;
    std::string scenario_path;
    std::string algo = "pso";
    std::uint64_t seed = 1;
    int threads = 0;  // 0: all cores
    opt::Budget budget;
    opt::AlgorithmSettings settings;
    std::vector<double> lower, upper;  // empty: the controller's default box
    // Early stop (docs/optimisation.md §9): same result, history and stop reason either way.
    bool early_stop = true;
    // Repeated points answered from their first evaluation (§9a): the same result either way.
    bool reuse = true;
    // Keep every evaluation's exact cost in the result (tuner --ioh-all; opt::RunOptions).
    bool record_evaluations = false;
};

// The cost under seeded random relative perturbations of one size (docs/optimisation.md §8).
struct FragilityPoint {
    double size = 0;                   // every gain g becomes g·(1 ± size), signs drawn at random
    std::optional<double> median_rel;  // of |Δcost|/|cost| over the directions; null: diverged
    std::optional<double> worst_rel;   // null when a direction diverged
    int diverged = 0;                  // directions whose perturbed gains diverge
};

struct Sensitivity {
    double gain_nudge_rel = 0;  // max |Δcost|/cost over ±1e-9 relative nudges of each gain
    std::optional<double> half_dt_rel;      // |cost(dt/2) − cost|/cost; null if dt/2 diverges
    std::optional<double> double_dt_rel;    // at 2·dt; null if it diverges or N is odd
    bool double_dt_possible = false;        // N even (and a sensor delay even): 2·dt is defined
    std::vector<FragilityPoint> fragility;  // kFragilitySizes, in order
    double threshold = 0.05;
    bool fragile = false;  // worst at 1e-3, or dt/2, moves the cost by more than threshold
    // The median change at the smallest size (1e-6) is above kNarrowDip: the cost found is a
    // narrow dip that no rig's gains are exact enough to reproduce (said in the verdict).
    bool narrow_dip = false;
    std::string verdict;  // one line saying so
};

inline constexpr double kFragilitySizes[] = {1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1};
inline constexpr int kFragilityDirections = 8;
inline constexpr double kFragilityThreshold = 0.05;
inline constexpr double kNarrowDip = 0.01;

// The fragility curve of `gains` on `engine`: for each size, kFragilityDirections sign vectors
// s ∈ {−1, +1}^n (drawn once from opt::Rng(seed), the same for every size), the costs of the
// gains g_i·(1 + size·s_i) as one batch, and their relative change from `base`. Throws
// BatchCancelled.
std::vector<FragilityPoint> fragility_curve(CostEngine& engine, const std::vector<double>& gains,
                                            double base, std::span<const double> sizes,
                                            std::uint64_t seed);

struct TuneOutcome {
    opt::Result result;
    ScenarioEvaluation best;  // the best gains re-simulated: cost and nominal metrics
    std::optional<Sensitivity> sensitivity;
    // The scenario's limits checked on every simulated plant for the best gains (empty: none).
    std::vector<LimitCheck> limits;
    bool feasible = true;  // every limit holds on every plant (true without limits)
};

// "limits      feasible: peak_u 5.8 <= 6 (margin 0.2) ..." lines; empty without limits.
std::string limits_text(const std::vector<LimitCheck>& checks, const Scenario& scenario);
nlohmann::ordered_json limits_json(const std::vector<LimitCheck>& checks);

// The best gains' cost on the scenario's nominal plant (its weights, limits' penalty included),
// when the scenario's cost leaves that plant out: it simulates plant variants and none of them
// is the nominal plant (every factor 1). Null otherwise, or when the nominal plant diverged.
std::optional<double> nominal_plant_cost(const Scenario& scenario, const TuneOutcome& outcome);

// A tuning request's fields (apps/common/job_fields.hpp) as text and numbers, before validation.
// Filled from the command line by `tuner` and from a request's body by the service, so both reject
// a bad request with the same message.
struct TuneFields {
    std::string algo = "pso";
    std::string controller;
    std::string scenario_path;         // used when `scenario` is unset
    std::optional<Scenario> scenario;  // already parsed (the service's inline scenarios)
    std::int64_t seed = 1;
    int threads = 0;
    std::optional<std::int64_t> max_evals, swarm, iterations;
    std::optional<double> time_limit, target;
    bool early_stop = true;  // tuner --no-early-stop: false
    bool reuse = true;       // tuner --no-reuse: false
};

// Validates the fields in the tuner's order and builds the request. Throws FieldError naming the
// field ("max_evals: must be at least 1, got 0"); run_guarded says it as the flag.
TuneRequest build_tune_request(const TuneFields& fields);

// Checks the request's algorithm name and settings; FieldError("algo", ...) when bad.
std::unique_ptr<opt::Optimizer> probe_algorithm(const TuneRequest& request);

// The tuning box (docs/optimisation.md §1): the controller's default box with some gains moved.
// One rule for both forms: each entry names a gain of the controller, once, with finite
// lower < upper.
// The command line's text form, "c=1:10,k1=0.1:20"; errors are UsageErrors naming `flag`.
// parse_bounds_text reads the items without knowing the controller (tuner submit sends them to
// the service as the JSON form); apply_bounds_flag also checks them against the controller.
struct BoundsItem {
    std::string name, given;  // given: the item's "LO:HI" as typed
    double lower = 0, upper = 0;
};
std::vector<BoundsItem> parse_bounds_text(const std::string& flag, const std::string& text);
nlohmann::ordered_json bounds_text_to_json(const std::string& flag, const std::string& text);
void apply_bounds_flag(const std::string& flag, const std::string& text, ControllerKind controller,
                       std::vector<double>& lower, std::vector<double>& upper);
// JSON's object form, {"c": [1, 10], "k1": [0.1, 20]} (suites, service requests); errors are
// InputErrors naming `source` and the field `path`.NAME.
void apply_bounds_json(const nlohmann::ordered_json& bounds, const std::string& source,
                       const std::string& path, ControllerKind controller,
                       std::vector<double>& lower, std::vector<double>& upper);

// A Problem whose batch objective is the engine (penalty for divergence, docs/model.md §6).
opt::Problem make_problem(CostEngine& engine, const std::vector<double>& lower,
                          const std::vector<double>& upper);

// Ways to reach into a tuning run (the MPI build spreads the batches over ranks with them).
struct TuningHooks {
    // Replaces the engine's batch objective; empty: CostEngine::evaluate via make_problem.
    std::function<opt::BatchObjective(CostEngine&)> objective;
    // Called once the optimiser has returned, before the best gains are re-simulated.
    std::function<void()> after_search;
};

TuneOutcome run_tuning(const TuneRequest& request, const opt::Observer& observer = {},
                       const std::atomic<bool>* cancel = nullptr, bool with_sensitivity = true,
                       const TuningHooks& hooks = {});

// docs/optimisation.md §8: how fragile the optimum is (gain nudges of 1e-9 relative, random
// perturbations of 1e-6 … 1e-1, dt/2 and 2·dt).
// nullopt when *cancel became true before it was done (checked between simulations).
// Also the fragility curve (seeded by `seed`), the cost at 2·dt and the verdict against
// `threshold`; the rollouts run on a cost engine of `threads` threads.
std::optional<Sensitivity> cost_sensitivity(const Scenario& scenario, ControllerKind controller,
                                            const std::vector<double>& gains,
                                            const std::atomic<bool>* cancel = nullptr,
                                            std::uint64_t seed = 1, int threads = 0,
                                            double threshold = kFragilityThreshold);

// The text lines `tuner` and `tuner check` print for a sensitivity (each starts with its label).
std::string sensitivity_text(const Sensitivity& s);
nlohmann::ordered_json sensitivity_json(const Sensitivity& s);

// The box a request tunes in: its own, or the controller's default when it names none.
struct TuningBox {
    std::vector<double> lower, upper;
};
TuningBox tuning_box(const TuneRequest& request);

// The gains of `x` that sit on a bound of the box, as "NAME:lower" or "NAME:upper", in gain
// order. "On" means within 1e-6 of the box's width: an optimiser that ends there was stopped
// by the box, and the optimum may lie outside it.
std::vector<std::string> gains_at_bound(const std::vector<std::string>& names,
                                        const std::vector<double>& x, const TuningBox& box);

// A wider box for the gains at a bound, as a --bounds value ("c=0.1:39.9,k1=0.01:50"): an upper
// bound moves out by the box's width, a positive lower bound to a tenth of itself. Gains at a
// lower bound of 0 or below are left out (the sign of a gain is part of the law). Empty when
// nothing can be widened.
std::string widened_bounds(const std::vector<std::string>& names, const std::vector<double>& x,
                           const TuningBox& box);

// The object `tuner --json` prints (docs/cli.md §3), plus the best gains' metrics and sensitivity.
nlohmann::ordered_json tune_result_json(const TuneRequest& request, const TuneOutcome& outcome,
                                        const std::optional<std::string>& history_path);

}  // namespace pendulum::app
