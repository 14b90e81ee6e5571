#pragma once
// Closed-loop rollouts (docs/model.md §5) and the scenario cost over plant variants (§8).
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/controller.hpp"
#include "core/kernel_types.hpp"
#include "core/metrics.hpp"
#include "core/scenario.hpp"

namespace pendulum {

// One sample of a recorded trajectory (simulate --trajectory): the true state, the reference,
// the error and applied u the metrics use, the true disturbance, what the law measured, and the
// law's own signals (controller_info(kind).trace_names, in that order; the rest 0).
struct TrajectorySample {
    double t, theta, omega, theta_ref, error, u, phi;
    double theta_meas, omega_meas;
    double trace[kMaxTrace];
};

struct RolloutResult {
    bool diverged = false;
    std::int64_t diverged_at = -1;  // sample index k at which the state left the finite box
    Metrics metrics;                // meaningful only when !diverged
};

// Rolls out `controller` with `gains` on `simulated` (the plant that moves), while the control
// law uses the scenario's nominal plant. Allocates nothing unless `trajectory` is given (or the
// scenario lists more than four disturbances, or has a sensor delay); the controller and mode
// are resolved once, before the time loop. Both modes run the batched path's kernel with one
// lane (core/rollout_kernel.hpp), so a batched rollout of the same pair gives the same bits.
RolloutResult rollout(const Scenario& scenario, ControllerKind controller,
                      std::span<const double> gains, const PlantParams& simulated,
                      std::vector<TrajectorySample>* trajectory = nullptr);

// A trajectory's columns: t, theta, omega, theta_ref, error, u, the law's trace names, phi, and
// theta_meas, omega_meas when the scenario has a sensor.
std::vector<std::string> trajectory_columns(ControllerKind controller, const Scenario& scenario);
// One sample's values, in trajectory_columns' order.
std::vector<double> trajectory_values(const TrajectorySample& sample, ControllerKind controller,
                                      const Scenario& scenario);
// The samples as CSV with a header row, each value with `digits` significant digits.
std::string trajectory_csv(ControllerKind controller, const Scenario& scenario,
                           const std::vector<TrajectorySample>& samples, int digits = 17);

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
