#pragma once
// The cost engine: evaluates batches of gain vectors on all cores. Each (gain vector, plant
// variant) pair is a job; the jobs run batch_width at a time through the batched kernel
// (core/batch_rollout.hpp), in zoh or continuous mode, one group per TBB task.
// Results are written by index, and a job's result does not depend on its group, so any thread
// count gives the same bits, and the same bits as `evaluate_scenario`.
#include <tbb/task_arena.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "core/batch_rollout.hpp"
#include "core/controller.hpp"
#include "core/scenario.hpp"

namespace pendulum {

// Thrown by CostEngine when its cancel flag stops a batch; no cost of that batch is returned.
struct BatchCancelled : std::exception {
    const char* what() const noexcept override { return "batch cancelled"; }
};

class CostEngine {
  public:
    // What an optimiser sees for a diverged (or non-finite) evaluation (docs/model.md §6).
    static constexpr double kDivergencePenalty = 1e9;

    // threads = 0: all cores.
    CostEngine(Scenario scenario, ControllerKind controller, int threads = 0);
    ~CostEngine();
    CostEngine(const CostEngine&) = delete;
    CostEngine& operator=(const CostEngine&) = delete;

    std::size_t dimension() const { return dimension_; }
    const Scenario& scenario() const { return scenario_; }
    ControllerKind controller() const { return controller_; }
    int threads() const { return threads_; }

    // gains: row-major, costs.size() rows of dimension() values. A diverged or non-finite cost,
    // or a gain vector with a non-finite entry, becomes kDivergencePenalty.
    // Thread-safe: concurrent calls share the arena.
    void evaluate(std::span<const double> gains, std::span<double> costs);
    double evaluate_one(std::span<const double> gains);

    // One gain vector rolled out on each of `plants` (the simulated plants; the law keeps the
    // scenario's nominal plant, as for plant variants), batch_width at a time on all cores,
    // summing the `wanted` metrics. results[i] has the bits of rollout(scenario(), controller(),
    // gains, plants[i]) for any thread count (tuner check's per-plant breakdown and Monte Carlo).
    // Not counted in evaluations(); stops with BatchCancelled like a batch.
    std::vector<RolloutResult> rollout_plants(std::span<const double> gains,
                                              std::span<const PlantParams> plants,
                                              MetricMask wanted = kEveryMetric);

    // The raw scenario cost (nullopt when diverged), without the penalty.
    std::vector<std::optional<double>> evaluate_raw(std::span<const double> gains,
                                                    std::size_t count);

    std::uint64_t evaluations() const { return evaluations_.load(std::memory_order_relaxed); }

    // Once *cancel is true, a batch under way stops between rollout groups and throws
    // BatchCancelled (a batch of long rollouts can take many seconds). nullptr: never.
    void set_cancel(const std::atomic<bool>* cancel) { cancel_ = cancel; }

    // The two halves of evaluate_raw, for spreading one batch over processes
    // (apps/mpi/mpi_support): a batch of `count` gain vectors is count × plants() jobs, job k being
    // gain vector k / plants() on plant variant k % plants(). Any split of the jobs gives the same
    // bits.
    std::size_t plants() const { return plants_.size(); }
    // Per-plant costs of jobs [begin, end) (nullopt: diverged, or a non-finite gain vector).
    std::vector<std::optional<double>> evaluate_plant_jobs(std::span<const double> gains,
                                                           std::size_t count, std::size_t begin,
                                                           std::size_t end);
    // Aggregates count × plants() per-plant costs into `count` scenario costs, as evaluate_raw.
    std::vector<std::optional<double>> finish_batch(
        std::span<const std::optional<double>> per_plant, std::size_t count);
    // The penalty rule of evaluate(): raw cost → what an optimiser sees.
    static void penalise(std::span<const std::optional<double>> raw, std::span<double> costs);

  private:
    Scenario scenario_;
    ControllerKind controller_;
    std::size_t dimension_;
    std::vector<PlantParams> plants_;
    int threads_;
    std::unique_ptr<tbb::task_arena> arena_;
    SimdTarget simd_target_;
    std::atomic<std::uint64_t> evaluations_{0};
    const std::atomic<bool>* cancel_ = nullptr;
};

}  // namespace pendulum
