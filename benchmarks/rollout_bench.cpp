// Microbenchmarks: rollout throughput, scalar (plant steps/s) and batched (particle-steps/s, a
// particle being one (gain vector, plant) lane), batch evaluation over threads, a whole paper
// PSO run, and the PSO's own overhead per iteration.
// Run: build/bin/rollout_bench [--benchmark_filter=...]
#include <benchmark/benchmark.h>
#include <tbb/info.h>

#include <algorithm>

#include "core/batch_rollout.hpp"
#include "core/cost_engine.hpp"
#include "core/simulator.hpp"
#include "optimizers/pso.hpp"

using namespace pendulum;

namespace {

Scenario scenario_named(const std::string& name, SimulationMode mode) {
    Scenario s = load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/" + name + ".json");
    s.mode = mode;
    return s;
}

void BM_Rollout(benchmark::State& state, ControllerKind kind, SimulationMode mode) {
    const Scenario s = scenario_named("paper-nominal", mode);
    const std::vector<double> gains = controller_info(kind).paper_gains;
    for (auto _ : state) {
        RolloutResult r = rollout(s, kind, gains, s.plant);
        benchmark::DoNotOptimize(r.metrics.itae);
    }
    state.SetItemsProcessed(state.iterations() * s.steps);  // plant steps per second
}

// The batched kernel on one core, in particle-steps per second (a particle: one (gain vector,
// plant) lane), on 32 lanes of paper-nominal. `spread` 0: the paper's gains, each lane nudged by
// 1e-6 so no two are alike, every metric summed: the like-for-like counterpart of BM_Rollout.
// `spread` 0.3: gains spread ±30% around the paper's and only the cost's metric summed, as a
// tuner sees them (lanes then sit in different quadrants of the sine: both kernels run).
void BM_RolloutBatch(benchmark::State& state, ControllerKind kind, SimdTarget target,
                     double spread) {
    const auto& targets = available_simd_targets();
    if (std::find(targets.begin(), targets.end(), target) == targets.end()) {
        state.SkipWithError("SIMD target not available on this CPU");
        return;
    }
    const Scenario s = scenario_named("paper-nominal", SimulationMode::zoh);
    constexpr int kLanes = 32;
    const auto& info = controller_info(kind);
    const std::size_t dim = info.dimension();
    std::vector<double> gains;
    for (int i = 0; i < kLanes; ++i)
        for (std::size_t j = 0; j < dim; ++j) {
            const double u =
                ((i * 7 + static_cast<int>(j) * 3) % kLanes) / (kLanes - 1.0);  // in [0, 1]
            gains.push_back(info.paper_gains[j] *
                            (spread > 0 ? 1 + spread * (2 * u - 1) : 1 + 1e-6 * i));
        }
    std::vector<RolloutJob> jobs;
    for (int i = 0; i < kLanes; ++i)
        jobs.push_back({std::span<const double>(gains).subspan(i * dim, dim), &s.plant});
    std::vector<RolloutResult> results(kLanes);
    const MetricMask metrics = spread > 0 ? cost_metrics(s) : kEveryMetric;
    for (auto _ : state) {
        rollout_batch(s, kind, jobs, results, target, metrics);
        benchmark::DoNotOptimize(results.data());
    }
    state.SetItemsProcessed(state.iterations() * kLanes * s.steps);  // particle-steps per second
}

// 30 gain vectors (one PSO swarm) on hardware-robust: 240 rollouts per batch.
void BM_BatchHardwareRobust(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    CostEngine engine(scenario_named("hardware-robust", SimulationMode::zoh),
                      ControllerKind::astsmc, threads);
    const auto& info = controller_info(ControllerKind::astsmc);
    std::vector<double> gains;
    for (int i = 0; i < 30; ++i)
        for (std::size_t j = 0; j < info.dimension(); ++j)
            gains.push_back(info.lower[j] +
                            (info.upper[j] - info.lower[j]) * ((i * 7 + j * 3) % 11) / 10.0);
    std::vector<double> costs(30);
    for (auto _ : state) {
        engine.evaluate(gains, costs);
        benchmark::DoNotOptimize(costs.data());
    }
    state.SetItemsProcessed(state.iterations() * 30);  // gain vectors per second
    state.counters["threads"] = threads;
}

// What `tuner --algo pso --controller stsmc` spends on tuning: the paper preset's 3000
// evaluations (100 iterations of 30 particles) on paper-nominal, through the cost engine.
void BM_PsoPaperNominal(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    CostEngine engine(scenario_named("paper-nominal", SimulationMode::zoh), ControllerKind::stsmc,
                      threads);
    opt::Problem p;
    p.lower = controller_info(ControllerKind::stsmc).lower;
    p.upper = controller_info(ControllerKind::stsmc).upper;
    p.objective = [&engine](std::span<const double> x, std::span<double> f) {
        engine.evaluate(x, f);
    };
    const opt::Pso pso(opt::PsoOptions::preset_named("paper"));
    opt::RunOptions o;
    o.seed = 1;
    for (auto _ : state) {
        const opt::Result r = pso.minimize(p, o);
        benchmark::DoNotOptimize(r.best_cost);
    }
    state.SetItemsProcessed(state.iterations() * 3000);  // evaluations per second
    state.counters["threads"] = threads;
}

// The PSO's own work per iteration: a free objective, so only the swarm update is timed.
void BM_PsoOverheadPerIteration(benchmark::State& state) {
    opt::Problem p;
    p.lower = {0.1, 0.1, 0.1};
    p.upper = {20, 50, 50};
    p.objective = [](std::span<const double> x, std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i) f[i] = x[3 * i];
    };
    const opt::Pso pso(opt::PsoOptions::preset_named("paper"));
    opt::RunOptions o;
    for (auto _ : state) {
        const opt::Result r = pso.minimize(p, o);
        benchmark::DoNotOptimize(r.best_cost);
    }
    state.SetItemsProcessed(state.iterations() * 100);  // iterations per second
}

}  // namespace

BENCHMARK_CAPTURE(BM_Rollout, smc_zoh, ControllerKind::smc, SimulationMode::zoh);
BENCHMARK_CAPTURE(BM_Rollout, stsmc_zoh, ControllerKind::stsmc, SimulationMode::zoh);
BENCHMARK_CAPTURE(BM_Rollout, astsmc_zoh, ControllerKind::astsmc, SimulationMode::zoh);
BENCHMARK_CAPTURE(BM_Rollout, smc_continuous, ControllerKind::smc, SimulationMode::continuous);
BENCHMARK_CAPTURE(BM_Rollout, stsmc_continuous, ControllerKind::stsmc, SimulationMode::continuous);
BENCHMARK_CAPTURE(BM_Rollout, astsmc_continuous, ControllerKind::astsmc,
                  SimulationMode::continuous);
BENCHMARK_CAPTURE(BM_RolloutBatch, smc_zoh, ControllerKind::smc, SimdTarget::avx2, 0.0);
BENCHMARK_CAPTURE(BM_RolloutBatch, stsmc_zoh, ControllerKind::stsmc, SimdTarget::avx2, 0.0);
BENCHMARK_CAPTURE(BM_RolloutBatch, astsmc_zoh, ControllerKind::astsmc, SimdTarget::avx2, 0.0);
BENCHMARK_CAPTURE(BM_RolloutBatch, smc_zoh_spread, ControllerKind::smc, SimdTarget::avx2, 0.3);
BENCHMARK_CAPTURE(BM_RolloutBatch, stsmc_zoh_spread, ControllerKind::stsmc, SimdTarget::avx2, 0.3);
BENCHMARK_CAPTURE(BM_RolloutBatch, astsmc_zoh_spread, ControllerKind::astsmc, SimdTarget::avx2,
                  0.3);
BENCHMARK_CAPTURE(BM_RolloutBatch, smc_zoh_avx512, ControllerKind::smc, SimdTarget::avx512, 0.0);
BENCHMARK_CAPTURE(BM_RolloutBatch, stsmc_zoh_avx512, ControllerKind::stsmc, SimdTarget::avx512,
                  0.0);
BENCHMARK_CAPTURE(BM_RolloutBatch, astsmc_zoh_avx512, ControllerKind::astsmc, SimdTarget::avx512,
                  0.0);
BENCHMARK_CAPTURE(BM_RolloutBatch, stsmc_zoh_spread_avx512, ControllerKind::stsmc,
                  SimdTarget::avx512, 0.3);
BENCHMARK_CAPTURE(BM_RolloutBatch, smc_zoh_generic, ControllerKind::smc, SimdTarget::generic, 0.0);
BENCHMARK_CAPTURE(BM_RolloutBatch, stsmc_zoh_generic, ControllerKind::stsmc, SimdTarget::generic,
                  0.0);
BENCHMARK_CAPTURE(BM_RolloutBatch, astsmc_zoh_generic, ControllerKind::astsmc, SimdTarget::generic,
                  0.0);
BENCHMARK(BM_BatchHardwareRobust)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PsoPaperNominal)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PsoOverheadPerIteration)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
