#pragma once
// The cost engine: evaluates batches of gain vectors on all cores. Each (gain vector, plant
// variant) pair is a job; the jobs run batch_width at a time through the batched kernel
// (core/batch_rollout.hpp), in zoh or continuous mode, one group per TBB task.
// Results are written by index, and a job's result does not depend on its group, so any thread
// count gives the same bits, and the same bits as `evaluate_scenario`.
#include <tbb/task_arena.h>

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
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

    // What evaluate writes, with thresholds, for an evaluation that early stop abandoned: its cost
    // is at or above its threshold, and nothing more is known. Never a cost.
    static constexpr double kAbandoned = std::numeric_limits<double>::infinity();

    // evaluate with a threshold per gain vector (docs/optimisation.md §9): costs[i] is what
    // evaluate gives, or kAbandoned once the rollouts prove that value ≥ thresholds[i] (so it is
    // not below it: a caller that only asks "is it below?" gets the same answer). A threshold
    // above kDivergencePenalty, or NaN, is not used; nor are any when early_stop() is false.
    void evaluate(std::span<const double> gains, std::span<const double> thresholds,
                  std::span<double> costs);

    // Early stop is possible when every term of the scenario cost is a running sum or maximum
    // that never decreases along a rollout (itae, iae, ise, itse, chattering, control_energy,
    // peak_u) with a weight ≥ 0; it is on unless switched off.
    bool early_stop_possible() const { return monotone_cost_; }
    bool early_stop() const { return early_stop_ && monotone_cost_; }
    void set_early_stop(bool on) { early_stop_ = on; }
    // Samples between two checks of the bound (K; default kEarlyStopEvery, measured in
    // benchmarks/rollout_bench.cpp). Changes no decision, only the work.
    static constexpr std::int64_t kEarlyStopEvery = 32;
    void set_early_stop_every(std::int64_t k);
    // Early stop in zoh merges the still-running lanes of a batch across SIMD groups
    // (rollout_batch_merged; docs/optimisation.md §9) after a chunk of 1 to kMergeChecks checks
    // (measured in benchmarks/rollout_bench.cpp: 1 cost paper-nominal, where lanes rarely end
    // early, 3-4 % for the groups' set-up); off: each group runs until its last lane is done.
    // Changes no result, only the work.
    static constexpr int kMergeChecks = 8;
    void set_early_stop_merging(bool on) { merge_ = on; }
    bool early_stop_merging() const { return merge_; }

    // Evaluations abandoned by early stop (counted in evaluations() too), and the particle-steps
    // simulated: per (gain vector, plant) job, the steps until its end, its divergence or its
    // abandonment.
    std::uint64_t abandoned() const { return abandoned_.load(std::memory_order_relaxed); }
    std::uint64_t particle_steps() const { return particle_steps_.load(std::memory_order_relaxed); }

    // One gain vector rolled out on each of `plants` (the simulated plants; the law keeps the
    // scenario's nominal plant, as for plant variants), batch_width at a time on all cores,
    // summing the `wanted` metrics. results[i] has the bits of rollout(scenario(), controller(),
    // gains, plants[i]) for any thread count (tuner check's per-plant breakdown and Monte Carlo).
    // Not counted in evaluations(); stops with BatchCancelled like a batch.
    std::vector<RolloutResult> rollout_plants(std::span<const double> gains,
                                              std::span<const PlantParams> plants,
                                              MetricMask wanted = kEveryMetric);

    // Each of `count` gain vectors (row-major) rolled out on every plant the scenario simulates,
    // batch_width jobs at a time on all cores, summing the `wanted` metrics: results[i * plants() +
    // p] has the bits of rollout(scenario(), controller(), gains_i, plants p) for any thread count
    // (tuner pareto's per-evaluation metrics). A gain vector with a non-finite entry is diverged on
    // every plant. Counted in evaluations(); stops with BatchCancelled like a batch.
    std::vector<RolloutResult> rollout_batch_metrics(std::span<const double> gains,
                                                     std::size_t count, MetricMask wanted);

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
    // evaluate_plant_jobs with optional per-job thresholds; abandoned[k - begin] set for a job
    // early stop abandoned (its slot then holds no cost).
    std::vector<std::optional<double>> plant_jobs(std::span<const double> gains, std::size_t count,
                                                  std::size_t begin, std::size_t end,
                                                  std::span<const double> thresholds,
                                                  std::vector<unsigned char>* abandoned);

    Scenario scenario_;
    ControllerKind controller_;
    std::size_t dimension_;
    std::vector<PlantParams> plants_;
    int threads_;
    std::unique_ptr<tbb::task_arena> arena_;
    SimdTarget simd_target_;
    std::atomic<std::uint64_t> evaluations_{0};
    std::atomic<std::uint64_t> abandoned_{0};
    std::atomic<std::uint64_t> particle_steps_{0};
    bool monotone_cost_ = false;
    bool early_stop_ = true;
    bool merge_ = true;
    std::int64_t early_stop_every_ = kEarlyStopEvery;
    const std::atomic<bool>* cancel_ = nullptr;
    // Per gain vector of the last batch with thresholds, the sample where its last job ended
    // (done, diverged or abandoned): the next such batch of the same size groups its vectors by
    // it (plant_jobs). Only the order of the work depends on it, never a result.
    std::mutex stop_hint_mutex_;
    std::vector<std::int64_t> stop_hint_;
};

}  // namespace pendulum
