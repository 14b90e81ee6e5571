// Microbenchmarks: rollout throughput of every controller of the registry in both modes, scalar
// (plant steps/s) and batched on every SIMD target the CPU has (particle-steps/s, a particle
// being one (gain vector, plant) lane; the counter ns_per_step is its inverse), batch evaluation
// over threads, a whole paper PSO run, and the PSO's own overhead per iteration.
// Run: build/bin/rollout_bench [--benchmark_filter=...]
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <algorithm>
#include <cmath>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/batch_evaluators/thread_bfe.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>

#include "apps/check/robustness.hpp"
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

// ns per item, from a count of items: Google Benchmark divides a rate counter by the time, and
// kInvert turns that over, so items·1e-9 gives ns per item.
benchmark::Counter ns_per(double items) {
    return benchmark::Counter(items * 1e-9,
                              benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_Rollout(benchmark::State& state, ControllerKind kind, SimulationMode mode) {
    const Scenario s = scenario_named("paper-nominal", mode);
    const std::vector<double> gains = controller_info(kind).example_gains;
    for (auto _ : state) {
        RolloutResult r = rollout(s, kind, gains, s.plant);
        benchmark::DoNotOptimize(r.metrics.itae);
    }
    state.SetItemsProcessed(state.iterations() * s.steps);  // plant steps per second
    state.counters["ns_per_step"] = ns_per(static_cast<double>(state.iterations() * s.steps));
}

// The batched kernel on one core, in particle-steps per second (a particle: one (gain vector,
// plant) lane), on 32 lanes of paper-nominal. `spread` 0: the law's example gains (the paper's
// where it has them), each lane nudged by 1e-6 so no two are alike, every metric summed: the
// like-for-like counterpart of BM_Rollout. `spread` 0.3: gains spread ±30% around them and only
// the cost's metric summed, as a tuner sees them (lanes then sit in different quadrants of the
// sine: both kernels run).
void BM_RolloutBatch(benchmark::State& state, ControllerKind kind, SimulationMode mode,
                     SimdTarget target, double spread) {
    const auto& targets = available_simd_targets();
    if (std::find(targets.begin(), targets.end(), target) == targets.end()) {
        state.SkipWithError("SIMD target not available on this CPU");
        return;
    }
    const Scenario s = scenario_named("paper-nominal", mode);
    constexpr int kLanes = 32;
    const auto& info = controller_info(kind);
    const std::size_t dim = info.dimension();
    std::vector<double> gains;
    for (int i = 0; i < kLanes; ++i)
        for (std::size_t j = 0; j < dim; ++j) {
            const double u =
                ((i * 7 + static_cast<int>(j) * 3) % kLanes) / (kLanes - 1.0);  // in [0, 1]
            gains.push_back(info.example_gains[j] *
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
    state.counters["ns_per_step"] =
        ns_per(static_cast<double>(state.iterations() * kLanes * s.steps));
}

// 30 gain vectors (one PSO swarm) on hardware-robust: 240 rollouts per batch.
void BM_BatchHardwareRobust(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    CostEngine engine(scenario_named("hardware-robust", SimulationMode::zoh),
                      controller_kind("astsmc"), threads);
    const auto& info = controller_info(controller_kind("astsmc"));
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

// `tuner check`'s Monte Carlo (issue 15: well under a second on 2 cores): the nominal plant, the
// eight corners and 256 seeded plant samples of hardware-robust for the paper's STSMC gains, on
// the cost engine with every metric summed; Arg: threads.
void BM_CheckHardwareRobust(benchmark::State& state) {
    check::CheckRequest req;
    req.scenario = scenario_named("hardware-robust", SimulationMode::zoh);
    req.controller = controller_kind("stsmc");
    req.gains = controller_info(req.controller).paper_gains;
    req.samples = 256;
    req.spread = check::default_spread(req.scenario);
    req.threads = static_cast<int>(state.range(0));
    for (auto _ : state) {
        const auto report = check::run_check(req);
        benchmark::DoNotOptimize(report.monte_carlo.cost);
    }
    state.SetItemsProcessed(state.iterations() * 256);  // Monte Carlo samples per second
    state.counters["threads"] = static_cast<double>(req.threads);
}

// What `tuner --algo pso --controller stsmc` spends on tuning: the paper preset's 3000
// evaluations (100 iterations of 30 particles) on paper-nominal, through the cost engine.
void BM_PsoPaperNominal(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    CostEngine engine(scenario_named("paper-nominal", SimulationMode::zoh),
                      controller_kind("stsmc"), threads);
    opt::Problem p;
    p.lower = controller_info(controller_kind("stsmc")).lower;
    p.upper = controller_info(controller_kind("stsmc")).upper;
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

// Early stop (docs/optimisation.md §9): one `pso:paper` run (seed 1, 3000 evaluations) with
// (Arg 1) and without (Arg 0) thresholds, on 2nd Arg threads, checking the bound every 3rd Arg
// samples, merging still-running lanes across groups (4th Arg 1) or not. Counters: the
// particle-steps simulated per run (each (gain vector, plant) job's steps until its end, divergence
// or abandonment) and the evaluations abandoned; the real time per run is the wall time. The
// results are the same bits either way (tests/test_early_stop.cpp).
void BM_PsoEarlyStop(benchmark::State& state, const char* scenario, const char* controller) {
    const bool early = state.range(0) != 0;
    const int threads = static_cast<int>(state.range(1));
    const ControllerKind kind = controller_kind(controller);
    CostEngine engine(scenario_named(scenario, SimulationMode::zoh), kind, threads);
    engine.set_early_stop(early);
    engine.set_early_stop_every(state.range(2));
    engine.set_early_stop_merging(state.range(3) != 0);
    opt::Problem p;
    p.lower = controller_info(kind).lower;
    p.upper = controller_info(kind).upper;
    p.objective = [&engine](std::span<const double> x, std::span<double> f) {
        engine.evaluate(x, f);
    };
    p.bounded_objective = [&engine](std::span<const double> x, std::span<const double> t,
                                    std::span<double> f) { engine.evaluate(x, t, f); };
    p.non_finite_value = CostEngine::kDivergencePenalty;
    const opt::Pso pso(opt::PsoOptions::preset_named("paper"));
    opt::RunOptions o;
    o.seed = 1;
    o.early_stop = early;
    for (auto _ : state) {
        const opt::Result r = pso.minimize(p, o);
        benchmark::DoNotOptimize(r.best_cost);
    }
    const double runs = static_cast<double>(state.iterations());
    state.counters["particle_steps"] = static_cast<double>(engine.particle_steps()) / runs;
    state.counters["abandoned"] = static_cast<double>(engine.abandoned()) / runs;
    state.counters["threads"] = threads;
}

// pagmo2's own generational PSO on the realistic job (issue 18 item 3c: "≥ 10× pagmo2 in one
// run"), beside BM_PsoEarlyStop/hardware_robust_astsmc (the project's `pso:paper`, what
// `tuner --algo pso --controller astsmc --scenario hardware-robust.json` runs): pagmo's
// `pso_gen` (Clerc's constriction, ring topology) with a `thread_bfe` on Arg threads (TBB's
// global limit), 30 particles, the initial swarm plus 99 generations = the same 3000
// evaluations, each the project's scalar rollout cost of hardware-robust/astsmc
// (evaluate_scenario: the nominal plant and the 7 variants in turn, penalty for a divergence).
// This binary links libpagmo itself; the programs load it from the plug-in.
struct ScalarScenarioProblem {
    const Scenario* scenario = nullptr;
    ControllerKind kind{};
    pagmo::vector_double fitness(const pagmo::vector_double& x) const {
        const auto cost = evaluate_scenario(*scenario, kind, x).cost;
        return {cost && std::isfinite(*cost) ? *cost : CostEngine::kDivergencePenalty};
    }
    std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
        return {controller_info(kind).lower, controller_info(kind).upper};
    }
    // Pure: reads the scenario only, so thread_bfe may call it from every thread at once.
    pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::constant; }
};

void BM_PagmoPsoGenRealistic(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(threads));
    const Scenario s = scenario_named("hardware-robust", SimulationMode::zoh);
    const pagmo::problem prob{ScalarScenarioProblem{&s, controller_kind("astsmc")}};
    double evaluations = 0;
    for (auto _ : state) {
        const pagmo::bfe bfe{pagmo::thread_bfe{}};
        pagmo::population pop(prob, bfe, 30, 1u);
        pagmo::pso_gen algo(99, 0.7298, 2.05, 2.05, 0.5, 5, 2, 4, false, 1u);
        algo.set_bfe(bfe);
        pop = algo.evolve(pop);
        benchmark::DoNotOptimize(pop.champion_f());
        evaluations += static_cast<double>(pop.get_problem().get_fevals());
    }
    state.counters["evaluations"] = evaluations / static_cast<double>(state.iterations());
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

// One CostEngine::evaluate of a 30-vector batch (a PSO swarm) of stsmc on one thread, on
// paper-nominal (Arg 5000: its 5000 steps) or on the same scenario cut to 10 steps (Arg 10),
// where the call's own overhead shows. benchmarks/python_overhead.py times the same batches
// through the Python module and reports the per-evaluation overhead against this.
void BM_EngineBatch30(benchmark::State& state) {
    Scenario s = scenario_named("paper-nominal", SimulationMode::zoh);
    s.steps = state.range(0);
    s.horizon = static_cast<double>(s.steps) * s.dt;
    CostEngine engine(s, controller_kind("stsmc"), 1);
    const auto& info = controller_info(engine.controller());
    std::vector<double> x;
    for (int i = 0; i < 30; ++i)
        for (std::size_t j = 0; j < info.dimension(); ++j)
            x.push_back(info.lower[j] + (info.upper[j] - info.lower[j]) * (i + 0.5) / 30.0);
    std::vector<double> f(30);
    for (auto _ : state) {
        engine.evaluate(x, f);
        benchmark::DoNotOptimize(f.data());
    }
    state.SetItemsProcessed(state.iterations() * 30);  // evaluations per second
    state.counters["ns_per_eval"] = ns_per(static_cast<double>(state.iterations() * 30));
}

}  // namespace

// Every controller in both modes: scalar, then batched on each SIMD target, zoh beside
// continuous (names BM_Rollout/LAW_MODE and BM_RolloutBatch/LAW_MODE_TARGET).
int register_rollout_benchmarks() {
    const SimulationMode modes[] = {SimulationMode::zoh, SimulationMode::continuous};
    for (const auto& c : all_controllers())
        for (SimulationMode mode : modes)
            benchmark::RegisterBenchmark(
                fmt::format("BM_Rollout/{}_{}", c.name, mode_name(mode)).c_str(),
                [kind = c.kind, mode](benchmark::State& st) { BM_Rollout(st, kind, mode); });
    for (SimdTarget target : {SimdTarget::avx512, SimdTarget::avx2, SimdTarget::generic})
        for (const auto& c : all_controllers())
            for (SimulationMode mode : modes)
                benchmark::RegisterBenchmark(fmt::format("BM_RolloutBatch/{}_{}_{}", c.name,
                                                         mode_name(mode), simd_target_name(target))
                                                 .c_str(),
                                             [kind = c.kind, mode, target](benchmark::State& st) {
                                                 BM_RolloutBatch(st, kind, mode, target, 0.0);
                                             });
    for (SimdTarget target : {SimdTarget::avx512, SimdTarget::avx2})
        for (const char* name : {"smc", "stsmc", "astsmc"})
            benchmark::RegisterBenchmark(
                fmt::format("BM_RolloutBatch/{}_zoh_spread_{}", name, simd_target_name(target))
                    .c_str(),
                [kind = controller_kind(name), target](benchmark::State& st) {
                    BM_RolloutBatch(st, kind, SimulationMode::zoh, target, 0.3);
                });
    return 0;
}
[[maybe_unused]] const int kRegistered = register_rollout_benchmarks();

BENCHMARK(BM_BatchHardwareRobust)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CheckHardwareRobust)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PsoPaperNominal)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
// {early stop off, on without and with merging} x {1, 2 threads} at K = 32, and K = 8 ... 256 on
// 2 threads (merging).
void early_stop_args(benchmark::internal::Benchmark* b) {
    for (int threads : {1, 2}) {
        b->Args({0, threads, CostEngine::kEarlyStopEvery, 0});
        for (int merge : {0, 1}) b->Args({1, threads, CostEngine::kEarlyStopEvery, merge});
    }
    for (int k : {8, 16, 64, 128, 256}) b->Args({1, 2, k, 1});
    b->ArgNames({"early", "threads", "every", "merge"});
}
BENCHMARK_CAPTURE(BM_PsoEarlyStop, paper_nominal_stsmc, "paper-nominal", "stsmc")
    ->Apply(early_stop_args)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PsoEarlyStop, paper_load_astsmc, "paper-load", "astsmc")
    ->Apply(early_stop_args)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PsoEarlyStop, hardware_robust_astsmc, "hardware-robust", "astsmc")
    ->Apply(early_stop_args)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
// Beside BM_PsoEarlyStop in one run, e.g. --benchmark_filter=
// 'hardware_robust_astsmc/early:1/threads:./every:32/|BM_PagmoPsoGen'
BENCHMARK(BM_PagmoPsoGenRealistic)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PsoOverheadPerIteration)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EngineBatch30)->Arg(10)->Arg(5000)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
