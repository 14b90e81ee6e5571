#pragma once
// The rollout kernel's plain inputs (core/rollout_kernel.hpp) built from a scenario, gains and a
// simulated plant: the one place both the scalar and the batched path take them from.
#include <span>
#include <vector>

#include "core/kernel_types.hpp"
#include "core/scenario.hpp"
#include "core/simulator.hpp"

namespace pendulum {

// What every lane of a rollout of `scenario` shares, summing the `wanted` metrics. Keeps the
// disturbance list the setup points to, in place for short lists, so a scalar rollout
// allocates nothing.
class RolloutProblem {
  public:
    explicit RolloutProblem(const Scenario& scenario, MetricMask wanted = kEveryMetric);
    RolloutProblem(const RolloutProblem&) = delete;  // setup_ points into *this
    RolloutProblem& operator=(const RolloutProblem&) = delete;

    const RolloutSetup& setup() const { return setup_; }

  private:
    static constexpr int kInlineDisturbances = 4;
    DisturbanceTerm inline_disturbances_[kInlineDisturbances];
    std::vector<DisturbanceTerm> more_disturbances_;
    RolloutSetup setup_;
};

// One lane: the gains (at most kMaxGains, the rest 0) and the plant that moves.
LaneSpec lane_spec(const Scenario& scenario, std::span<const double> gains,
                   const PlantParams& simulated);

// A lane's outcome as `rollout` reports it.
RolloutResult rollout_result(const LaneOutcome& outcome, const MetricsSetup& metrics);

}  // namespace pendulum
