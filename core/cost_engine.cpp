#include "core/cost_engine.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <numeric>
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
    monotone_cost_ =
        !scenario_.cost.empty() &&
        std::all_of(scenario_.cost.begin(), scenario_.cost.end(), [](const auto& t) {
            return is_monotone_metric(t.metric) && std::isfinite(t.weight) && t.weight >= 0;
        });
}

void CostEngine::set_early_stop_every(std::int64_t k) {
    if (k < 1) throw std::invalid_argument("CostEngine: early stop interval must be >= 1");
    early_stop_every_ = k;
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
    return plant_jobs(gains, count, begin, end, {}, nullptr);
}

std::vector<std::optional<double>> CostEngine::plant_jobs(std::span<const double> gains,
                                                          std::size_t count, std::size_t begin,
                                                          std::size_t end,
                                                          std::span<const double> thresholds,
                                                          std::vector<unsigned char>* abandoned) {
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
    std::vector<std::size_t> job_vector;
    std::vector<double> job_threshold;
    slots.reserve(per_plant.size());
    jobs.reserve(per_plant.size());
    const bool early = !thresholds.empty() && abandoned;
    const std::size_t width = static_cast<std::size_t>(batch_width(simd_target_));
    // Early stop's lockstep (docs/optimisation.md §9): a group runs until its last lane is done,
    // so the vectors are grouped by where each one's jobs ended in the previous batch with
    // thresholds (a PSO sends particle i at index i every iteration), the longest first.
    // Only when no vector can straddle two groups (whole batch, width a multiple of the plant
    // count): a vector's lanes then meet the same bound at the same samples in any group, and
    // each job's result goes to its own slot, so only the order of the work changes.
    const bool regroup = early && begin == 0 && end == count * variants && width % variants == 0;
    std::vector<std::size_t> order(count);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::vector<std::int64_t> vector_stop;
    if (regroup) {
        vector_stop.assign(count, 0);
        std::lock_guard lock(stop_hint_mutex_);
        if (stop_hint_.size() == count)
            std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
                return stop_hint_[a] > stop_hint_[b];
            });
    }
    for (std::size_t ki = begin; ki < end; ++ki) {
        const std::size_t k = regroup ? order[ki / variants] * variants + ki % variants : ki;
        const auto g = gains.subspan(k / variants * dimension_, dimension_);
        if (!all_finite(g)) continue;
        slots.push_back(k - begin);
        jobs.push_back({g, &plants_[k % variants]});
        if (early) {
            // Only a threshold at or below the penalty is exact: a vector that diverges after its
            // bound passed the threshold gets the penalty, which must not be below it either.
            const double t = thresholds[k / variants];
            job_vector.push_back(k / variants);
            job_threshold.push_back(t <= kDivergencePenalty ? t : kAbandoned);
        }
    }
    BatchEarlyStop batch_early{};
    if (early) {
        abandoned->assign(per_plant.size(), 0);
        EarlyStop& es = batch_early.cost;
        es.every = early_stop_every_;
        es.terms = static_cast<int>(scenario_.cost.size());
        for (int t = 0; t < es.terms; ++t) {
            es.metric[t] = scenario_.cost[static_cast<std::size_t>(t)].metric;
            es.weight[t] = scenario_.cost[static_cast<std::size_t>(t)].weight;
        }
        es.mean = scenario_.aggregate == Aggregate::mean;
        es.plants = static_cast<double>(variants);
        batch_early.vector = job_vector;
        batch_early.threshold = job_threshold;
    }
    const std::int64_t N = scenario_.steps;
    // batch_width jobs per kernel call, in lockstep (core/batch_rollout.hpp), in either mode,
    // summing only the cost's metrics; a job's result does not depend on its group (nor on the
    // lane width: the one-lane kernel gives the same bits), so the grouping changes no bit.
    const MetricMask wanted = cost_metrics(scenario_);
    // Job j's result into its slot; returns its particle-steps.
    const auto take = [&](std::size_t j, const RolloutResult& r) -> std::uint64_t {
        std::int64_t ended = N;
        if (r.diverged) {
            ended = r.diverged_at;
        } else if (r.abandoned_at >= 0) {
            ended = r.abandoned_at;
            (*abandoned)[slots[j]] = 1;
        } else {
            per_plant[slots[j]] = weighted_cost(scenario_, r.metrics);
        }
        if (regroup) {  // a vector's jobs are all in one task: no other task writes here
            std::int64_t& v = vector_stop[job_vector[j]];
            v = std::max(v, ended);
        }
        return static_cast<std::uint64_t>(ended);
    };
    const auto run_group = [&](std::size_t group) {
        const std::size_t first = group * width;
        const auto group_jobs =
            std::span(jobs).subspan(first, std::min(width, jobs.size() - first));
        RolloutResult results[kMaxBatchWidth];
        // A lone job (a one-point method such as NLopt's, or the last of a batch) runs on the
        // one-lane kernel: same bits, without paying for the padding lanes.
        if (group_jobs.size() > 1 || early) {
            BatchEarlyStop group_early = batch_early;
            if (early) {
                group_early.vector = std::span(job_vector).subspan(first, group_jobs.size());
                group_early.threshold = std::span(job_threshold).subspan(first, group_jobs.size());
            }
            rollout_batch(scenario_, controller_, group_jobs, std::span(results, group_jobs.size()),
                          simd_target_, wanted, early ? &group_early : nullptr);
        } else {
            results[0] = rollout(scenario_, controller_, group_jobs[0].gains, *group_jobs[0].plant);
        }
        std::uint64_t steps = 0;
        for (std::size_t j = 0; j < group_jobs.size(); ++j) steps += take(first + j, results[j]);
        particle_steps_.fetch_add(steps, std::memory_order_relaxed);
    };
    // Merging (zoh): the vectors, longest first as ordered above, are dealt to one shard per
    // thread, each to the shard with the least work expected from the previous batch's ends
    // (lanes × samples); a shard runs its lanes in groups that merge as lanes finish
    // (rollout_batch_merged). Only the order of the work depends on the split.
    // Only where a shard gets two groups or more: with one group per thread (a 30-particle swarm
    // on one plant, 2 threads) there is nothing to merge, and chunking cost paper-nominal/stsmc
    // 4 % on a loaded machine.
    const bool merge = regroup && merge_ && scenario_.mode == SimulationMode::zoh &&
                       (jobs.size() + width - 1) / width > static_cast<std::size_t>(threads_) &&
                       std::any_of(job_threshold.begin(), job_threshold.end(),
                                   [](double t) { return t < kAbandoned; });
    if (merge) {
        const std::size_t shards =
            std::max<std::size_t>(1, std::min<std::size_t>(static_cast<std::size_t>(threads_),
                                                           (jobs.size() + width - 1) / width));
        std::vector<std::vector<std::size_t>> shard_jobs(shards);
        std::vector<double> load(shards, 0.0);
        {
            std::lock_guard lock(stop_hint_mutex_);
            const bool hinted = stop_hint_.size() == count;
            for (std::size_t begin = 0; begin < jobs.size();) {
                std::size_t end = begin + 1;
                while (end < jobs.size() && job_vector[end] == job_vector[begin]) ++end;
                const std::size_t s = static_cast<std::size_t>(
                    std::min_element(load.begin(), load.end()) - load.begin());
                const double length = hinted ? static_cast<double>(stop_hint_[job_vector[begin]])
                                             : static_cast<double>(N);
                load[s] += length * static_cast<double>(end - begin);
                for (std::size_t j = begin; j < end; ++j) shard_jobs[s].push_back(j);
                begin = end;
            }
        }
        // Each shard's jobs, thresholds and results live until every shard is done: a shard out
        // of work runs groups the others hand it (MergeShare), writing into their results.
        struct Shard {
            std::vector<RolloutJob> jobs;
            std::vector<std::size_t> vector;
            std::vector<double> threshold;
            std::vector<RolloutResult> results;
            BatchEarlyStop early;
        };
        std::vector<Shard> shard(shards);
        for (std::size_t i = 0; i < shards; ++i) {
            Shard& sh = shard[i];
            for (std::size_t j : shard_jobs[i]) {
                sh.jobs.push_back(jobs[j]);
                sh.vector.push_back(job_vector[j]);
                sh.threshold.push_back(job_threshold[j]);
            }
            sh.results.resize(sh.jobs.size());
            sh.early = batch_early;
            sh.early.vector = sh.vector;
            sh.early.threshold = sh.threshold;
        }
        MergeShare share;
        std::atomic<bool> stopped{false};
        const auto run_shard = [&](std::size_t i) {
            Shard& sh = shard[i];
            if (!rollout_batch_merged(scenario_, controller_, sh.jobs, sh.results, sh.early,
                                      kMergeChecks, simd_target_, wanted, cancel_, &share))
                stopped.store(true, std::memory_order_relaxed);
        };
        run_groups(*arena_, cancel_, shards, run_shard);
        if (stopped.load()) throw BatchCancelled();
        std::uint64_t steps = 0;
        for (std::size_t i = 0; i < shards; ++i)
            for (std::size_t j = 0; j < shard_jobs[i].size(); ++j)
                steps += take(shard_jobs[i][j], shard[i].results[j]);
        particle_steps_.fetch_add(steps, std::memory_order_relaxed);
    } else {
        const std::size_t groups = (jobs.size() + width - 1) / width;
        run_groups(*arena_, cancel_, groups, run_group);
    }
    if (regroup) {
        std::lock_guard lock(stop_hint_mutex_);
        stop_hint_ = std::move(vector_stop);
    }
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

std::vector<RolloutResult> CostEngine::rollout_batch_metrics(std::span<const double> gains,
                                                             std::size_t count, MetricMask wanted) {
    if (gains.size() != count * dimension_)
        throw std::invalid_argument(fmt::format("CostEngine: {} values for {} gain vectors of {}",
                                                gains.size(), count, dimension_));
    const std::size_t variants = plants_.size();
    std::vector<RolloutResult> results(count * variants);
    std::vector<std::size_t> slots;
    std::vector<RolloutJob> jobs;
    slots.reserve(results.size());
    jobs.reserve(results.size());
    for (std::size_t k = 0; k < results.size(); ++k) {
        const auto g = gains.subspan(k / variants * dimension_, dimension_);
        if (!all_finite(g)) {
            results[k].diverged = true;
            continue;
        }
        slots.push_back(k);
        jobs.push_back({g, &plants_[k % variants]});
    }
    const std::size_t width = static_cast<std::size_t>(batch_width(simd_target_));
    const auto run_group = [&](std::size_t group) {
        const std::size_t first = group * width;
        const std::size_t n = std::min(width, jobs.size() - first);
        RolloutResult out[kMaxBatchWidth];
        if (n > 1)
            rollout_batch(scenario_, controller_, std::span(jobs).subspan(first, n),
                          std::span(out, n), simd_target_, wanted);
        else
            out[0] = rollout(scenario_, controller_, jobs[first].gains, *jobs[first].plant);
        for (std::size_t j = 0; j < n; ++j) results[slots[first + j]] = out[j];
    };
    const std::size_t groups = (jobs.size() + width - 1) / width;
    run_groups(*arena_, cancel_, groups, run_group);
    evaluations_.fetch_add(count, std::memory_order_relaxed);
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

void CostEngine::evaluate(std::span<const double> gains, std::span<const double> thresholds,
                          std::span<double> costs) {
    const std::size_t count = costs.size();
    if (!early_stop()) return evaluate(gains, costs);
    if (thresholds.size() != count)
        throw std::invalid_argument(
            fmt::format("CostEngine: {} thresholds for {} gain vectors", thresholds.size(), count));
    const std::size_t variants = plants_.size();
    std::vector<unsigned char> abandoned;
    const auto per_plant = plant_jobs(gains, count, 0, count * variants, thresholds, &abandoned);
    // An abandoned job leaves its slot empty, as a diverged one does; a vector with a diverged
    // plant gets the penalty (its exact value), one with only abandoned ones kAbandoned.
    std::vector<std::optional<double>> filled(per_plant.begin(), per_plant.end());
    std::vector<unsigned char> vector_abandoned(count, 0);
    for (std::size_t k = 0; k < filled.size(); ++k)
        if (abandoned[k]) {
            filled[k] = 0.0;
            vector_abandoned[k / variants] = 1;
        }
    penalise(finish_batch(filled, count), costs);
    std::uint64_t dropped = 0;
    for (std::size_t i = 0; i < count; ++i) {
        if (!vector_abandoned[i]) continue;
        bool diverged = false;
        for (std::size_t p = 0; p < variants; ++p)
            diverged = diverged || (!per_plant[i * variants + p] && !abandoned[i * variants + p]);
        if (diverged) {
            costs[i] = kDivergencePenalty;
        } else {
            costs[i] = kAbandoned;
            ++dropped;
        }
    }
    abandoned_.fetch_add(dropped, std::memory_order_relaxed);
}

double CostEngine::evaluate_one(std::span<const double> gains) {
    double c = 0;
    evaluate(gains, std::span(&c, 1));
    return c;
}

}  // namespace pendulum
