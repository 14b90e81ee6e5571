#pragma once
// Closed-loop rollouts (docs/model.md §5) and the scenario cost over plant variants (§8).
#include <optional>
#include <span>
#include <vector>

#include "core/controller.hpp"
#include "core/metrics.hpp"
#include "core/scenario.hpp"

namespace pendulum {

// One sample of a recorded trajectory (simulate --trajectory).
struct TrajectorySample {
    double t, theta, omega, theta_ref, error, u, s, z, phihat, phi;
};

struct RolloutResult {
    bool diverged = false;
    std::int64_t diverged_at = -1;  // sample index k at which the state left the finite box
    Metrics metrics;                // meaningful only when !diverged
};

// Rolls out `controller` with `gains` on `simulated` (the plant that moves), while the control
// law and adaptation use the scenario's nominal plant. Allocates nothing unless `trajectory` is
// given (or the scenario lists more than four disturbances); the controller kind and mode are
// resolved once, before the time loop. zoh runs the batched path's kernel with one lane
// (core/rollout_kernel.hpp), so a batched rollout of the same pair gives the same bits.
RolloutResult rollout(const Scenario& scenario, ControllerKind controller,
                      std::span<const double> gains, const PlantParams& simulated,
                      std::vector<TrajectorySample>* trajectory = nullptr);

// Σ weight·metric in the scenario's order (docs/model.md §8).
double weighted_cost(const Scenario& scenario, const Metrics& metrics);

// The metrics weighted_cost reads: all a rollout must sum for the cost alone.
MetricMask cost_metrics(const Scenario& scenario);

// The plants one evaluation simulates: each variant in list order, or the nominal plant.
std::vector<PlantParams> simulated_plants(const Scenario& scenario);

// Aggregates per-plant costs (mean: sum in order, then divide; or max). nullopt if any diverged.
std::optional<double> aggregate_costs(const Scenario& scenario,
                                      std::span<const std::optional<double>> per_plant);

struct ScenarioEvaluation {
    std::optional<double> cost;  // null if any simulated plant diverged
    bool diverged = false;
    std::optional<Metrics> metrics;  // nominal plant's metrics; null if it diverged
};

// What `simulate` reports: the scenario cost plus the nominal plant's metrics (serial).
ScenarioEvaluation evaluate_scenario(const Scenario& scenario, ControllerKind controller,
                                     std::span<const double> gains);

}  // namespace pendulum
