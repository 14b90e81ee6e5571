// The cost of spreading a batch over MPI ranks (-DWITH_MPI=ON and benchmarks on). Run it the two
// ways issue #9 compares, on the same machine:
//
//   mpirun --allow-run-as-root -np 1 build/bin/mpi_bench --threads 2   # 1 rank x 2 threads
//   mpirun --allow-run-as-root -np 2 build/bin/mpi_bench --threads 1   # 2 ranks x 1 thread
//   mpirun --allow-run-as-root -np 2 build/bin/mpi_bench --threads 1 --one-step
//   mpirun --allow-run-as-root -np 2 build/bin/mpi_bench --threads 1 --latency-us 30
//
// --latency-us L emulates a link with a one-way latency of L µs: every message of the
// distributed evaluator is delivered L µs after it was sent (apps/mpi's TUNER_MPI_DELAY_US hook).
// benchmarks/mpi_latency/run.sh sweeps ranks × latencies across test hosts and plots the
// measured batch times beside the README's model.
//
// Rank 0 runs the benchmarks; the other ranks serve. A batch is one PSO swarm, 30 astsmc gain
// vectors on hardware-robust (8 plant variants: 240 rollouts of 1000 steps).
//  BM_DistributedBatch  the whole batch through DistributedEvaluator (one process: the engine)
//  BM_LocalShare        rank 0's own share of the jobs, on its own threads, without MPI
// So per-batch MPI overhead ≈ BM_DistributedBatch − BM_LocalShare (it includes waiting for the
// slowest rank). With --one-step the rollouts are one step long: the same messages (30 gain
// vectors out, 240 costs back) around almost no work, i.e. MPI's latency and copying per batch.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "apps/mpi/mpi_support.hpp"
#include "core/controller.hpp"
#include "core/cost_engine.hpp"
#include "core/scenario.hpp"

using namespace pendulum;
namespace mpi = pendulum::app::mpi;

namespace {

mpi::World g_world;
int g_threads = 1;
constexpr int kVectors = 30;

Scenario robust(bool one_step) {
    Scenario s =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/hardware-robust.json");
    if (one_step) {
        s.horizon = s.dt;
        s.steps = 1;
    }
    return s;
}

std::vector<double> swarm() {
    const auto& info = controller_info(controller_kind("astsmc"));
    std::vector<double> gains;
    for (int i = 0; i < kVectors; ++i)
        for (std::size_t j = 0; j < info.dimension(); ++j)
            gains.push_back(info.lower[j] + (info.upper[j] - info.lower[j]) *
                                                static_cast<double>((i * 7 + j * 3) % 11) / 10.0);
    return gains;
}

mpi::DistributedEvaluator* g_eval = nullptr;
CostEngine* g_engine = nullptr;

void counters(benchmark::State& state) {
    state.SetItemsProcessed(state.iterations() * kVectors);
    state.counters["ranks"] = g_world.size;
    state.counters["threads"] = g_threads;
    state.counters["latency_us"] = mpi::emulated_latency_s() * 1e6;
}

void BM_DistributedBatch(benchmark::State& state) {
    const auto gains = swarm();
    std::vector<double> costs(kVectors);
    for (auto _ : state) {
        g_eval->evaluate(gains, costs);
        benchmark::DoNotOptimize(costs.data());
    }
    counters(state);
}

void BM_LocalShare(benchmark::State& state) {
    const auto gains = swarm();
    const std::size_t jobs = kVectors * g_engine->plants();
    const auto [begin, end] = mpi::share_of(jobs, 0, g_world.size);
    for (auto _ : state) {
        auto per_plant = g_engine->evaluate_plant_jobs(gains, kVectors, begin, end);
        benchmark::DoNotOptimize(per_plant.data());
    }
    counters(state);
}

}  // namespace

int main(int argc, char** argv) {
    g_world = mpi::init(&argc, &argv);
    std::vector<char*> args;  // --threads N and --latency-us L are ours; the rest: Google Benchmark
    for (int i = 0; i < argc; ++i) {
        if (std::strcmp(argv[i], "--threads") == 0 && i + 1 < argc) {
            g_threads = std::atoi(argv[++i]);
            continue;
        }
        if (std::strcmp(argv[i], "--latency-us") == 0 && i + 1 < argc) {
            mpi::set_emulated_latency(std::atof(argv[++i]) * 1e-6);
            continue;
        }
        args.push_back(argv[i]);
    }
    bool one_step = false;
    for (auto it = args.begin(); it != args.end();)
        if (std::strcmp(*it, "--one-step") == 0) {
            one_step = true;
            it = args.erase(it);
        } else {
            ++it;
        }
    int n = static_cast<int>(args.size());
    CostEngine engine(robust(one_step), controller_kind("astsmc"), g_threads);
    mpi::DistributedEvaluator evaluator(engine, g_world);
    if (!g_world.root()) {
        evaluator.serve();
        return mpi::finalize(0);
    }
    g_eval = &evaluator;
    g_engine = &engine;
    benchmark::Initialize(&n, args.data());
    benchmark::RegisterBenchmark(one_step ? "BM_DistributedBatch/one_step" : "BM_DistributedBatch",
                                 BM_DistributedBatch)
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(one_step ? "BM_LocalShare/one_step" : "BM_LocalShare",
                                 BM_LocalShare)
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
    benchmark::RunSpecifiedBenchmarks();
    evaluator.stop();
    benchmark::Shutdown();
    return mpi::finalize(0);
}
