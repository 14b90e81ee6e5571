#include "core/cost_engine.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/batch_kernel.hpp"
#include "core/batch_rollout.hpp"
#include "core/simulator.hpp"

namespace pendulum {

CostEngine::CostEngine(Scenario scenario, ControllerKind controller, int threads)
    : scenario_(std::move(scenario)),
      controller_(controller),
      dimension_(controller_info(controller).dimension()),
      plants_(simulated_plants(scenario_)),
      threads_(threads > 0 ? threads : tbb::info::default_concurrency()),
      arena_(std::make_unique<tbb::task_arena>(threads_)),
      simd_target_(default_simd_target()) {
    if (batch_width(simd_target_) > kMaxBatchWidth)
        throw std::logic_error("CostEngine: batch kernel wider than kMaxBatchWidth");
}

CostEngine::~CostEngine() = default;

namespace {

bool all_finite(std::span<const double> g) {
    return std::all_of(g.begin(), g.end(), [](double x) { return std::isfinite(x); });
}

// Runs run_group(0 .. groups-1) on the arena's threads, one group per task; a set cancel flag
// stops the groups not yet started and ends the call with BatchCancelled.
template <class RunGroup>
void run_groups(tbb::task_arena& arena, const std::atomic<bool>* cancel, std::size_t groups,
                const RunGroup& run_group) {
    std::atomic<bool> cancelled{false};
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, groups, 1),
                          [&](const tbb::blocked_range<std::size_t>& range) {
                              for (std::size_t g = range.begin(); g != range.end(); ++g) {
                                  if (cancel && cancel->load(std::memory_order_relaxed)) {
                                      cancelled.store(true, std::memory_order_relaxed);
                                      return;
                                  }
                                  run_group(g);
                              }
                          });
    });
    if (cancelled.load()) throw BatchCancelled();
}

}  // namespace

std::vector<std::optional<double>> CostEngine::evaluate_raw(std::span<const double> gains,
                                                            std::size_t count) {
    const auto per_plant = evaluate_plant_jobs(gains, count, 0, count * plants_.size());
    return finish_batch(per_plant, count);
}

std::vector<std::optional<double>> CostEngine::evaluate_plant_jobs(std::span<const double> gains,
                                                                   std::size_t count,
                                                                   std::size_t begin,
                                                                   std::size_t end) {
    if (gains.size() != count * dimension_)
        throw std::invalid_argument(fmt::format("CostEngine: {} values for {} gain vectors of {}",
                                                gains.size(), count, dimension_));
    const std::size_t variants = plants_.size();
    if (begin > end || end > count * variants)
        throw std::invalid_argument(fmt::format("CostEngine: jobs [{}, {}) outside the batch's {}",
                                                begin, end, count * variants));
    // One slot per (gain vector, plant) job, in that order; filled in any order. A gain vector
    // with a non-finite entry is not run: its slots stay nullopt.
    std::vector<std::optional<double>> per_plant(end - begin);
    std::vector<std::size_t> slots;
    std::vector<RolloutJob> jobs;
    slots.reserve(per_plant.size());
    jobs.reserve(per_plant.size());
    for (std::size_t k = begin; k < end; ++k) {
        const auto g = gains.subspan(k / variants * dimension_, dimension_);
        if (!all_finite(g)) continue;
        slots.push_back(k - begin);
        jobs.push_back({g, &plants_[k % variants]});
    }
    // batch_width jobs per kernel call, in lockstep (core/batch_rollout.hpp), in either mode,
    // summing only the cost's metrics; a job's result does not depend on its group (nor on the
    // lane width: the one-lane kernel gives the same bits), so the grouping changes no bit.
    const std::size_t width = static_cast<std::size_t>(batch_width(simd_target_));
    const MetricMask wanted = cost_metrics(scenario_);
    const auto run_group = [&](std::size_t group) {
        const std::size_t first = group * width;
        const auto group_jobs =
            std::span(jobs).subspan(first, std::min(width, jobs.size() - first));
        RolloutResult results[kMaxBatchWidth];
        // A lone job (a one-point method such as NLopt's, or the last of a batch) runs on the
        // one-lane kernel: same bits, without paying for the padding lanes.
        if (group_jobs.size() > 1)
            rollout_batch(scenario_, controller_, group_jobs, std::span(results, group_jobs.size()),
                          simd_target_, wanted);
        else
            results[0] = rollout(scenario_, controller_, group_jobs[0].gains, *group_jobs[0].plant);
        for (std::size_t j = 0; j < group_jobs.size(); ++j)
            if (!results[j].diverged)
                per_plant[slots[first + j]] = weighted_cost(scenario_, results[j].metrics);
    };
    const std::size_t groups = (jobs.size() + width - 1) / width;
    run_groups(*arena_, cancel_, groups, run_group);
    return per_plant;
}

std::vector<RolloutResult> CostEngine::rollout_plants(std::span<const double> gains,
                                                      std::span<const PlantParams> plants,
                                                      MetricMask wanted) {
    if (gains.size() != dimension_)
        throw std::invalid_argument(
            fmt::format("CostEngine: {} gains for a law of {}", gains.size(), dimension_));
    std::vector<RolloutResult> results(plants.size());
    if (!all_finite(gains)) {
        for (auto& r : results) r.diverged = true;
        return results;
    }
    std::vector<RolloutJob> jobs;
    jobs.reserve(plants.size());
    for (const auto& p : plants) jobs.push_back({gains, &p});
    const std::size_t width = static_cast<std::size_t>(batch_width(simd_target_));
    const auto run_group = [&](std::size_t group) {
        const std::size_t first = group * width;
        const std::size_t n = std::min(width, jobs.size() - first);
        if (n > 1)
            rollout_batch(scenario_, controller_, std::span(jobs).subspan(first, n),
                          std::span(results).subspan(first, n), simd_target_, wanted);
        else
            results[first] = rollout(scenario_, controller_, gains, *jobs[first].plant);
    };
    const std::size_t groups = (jobs.size() + width - 1) / width;
    run_groups(*arena_, cancel_, groups, run_group);
    return results;
}

std::vector<std::optional<double>> CostEngine::finish_batch(
    std::span<const std::optional<double>> per_plant, std::size_t count) {
    const std::size_t variants = plants_.size();
    if (per_plant.size() != count * variants)
        throw std::invalid_argument(
            fmt::format("CostEngine: {} per-plant costs for {} gain vectors of {} plants",
                        per_plant.size(), count, variants));
    std::vector<std::optional<double>> out(count);
    for (std::size_t i = 0; i < count; ++i)
        out[i] = aggregate_costs(scenario_, per_plant.subspan(i * variants, variants));
    evaluations_.fetch_add(count, std::memory_order_relaxed);
    return out;
}

void CostEngine::penalise(std::span<const std::optional<double>> raw, std::span<double> costs) {
    for (std::size_t i = 0; i < costs.size(); ++i)
        costs[i] = raw[i] && std::isfinite(*raw[i]) ? *raw[i] : kDivergencePenalty;
}

void CostEngine::evaluate(std::span<const double> gains, std::span<double> costs) {
    penalise(evaluate_raw(gains, costs.size()), costs);
}

double CostEngine::evaluate_one(std::span<const double> gains) {
    double c = 0;
    evaluate(gains, std::span(&c, 1));
    return c;
}

}  // namespace pendulum
