// Early stop (docs/optimisation.md §9): a rollout whose cost so far already reaches its threshold
// is abandoned. Checked here: an abandoned value is only ever reported for a cost that is at or
// above its threshold (against the exact costs of the same engine with early stop off, and of the
// scalar rollout), never for one below it; non-monotone costs are never abandoned; the session
// never takes an abandoned value as a cost; a vector is abandoned at the first check where the
// cost of its rollouts cut at that sample reaches its threshold; and a PSO run gives the same
// best gains, best cost, history and stop reason bits with and without it, for every preset,
// several seeds, 1 and 2 threads, three laws and the three shipped scenarios of the paper and the
// rig.
#include <gtest/gtest.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <random>
#include <thread>

#include "apps/tuning/tuning.hpp"
#include "core/batch_rollout.hpp"
#include "core/cost_engine.hpp"
#include "core/simulator.hpp"
#include "optimizers/optimizer.hpp"
#include "unit_fixtures.hpp"

using namespace pendulum;

namespace {

using unit::load;
using unit::random_gains;

bool same_bits(double a, double b) {
    return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// Exact costs, then thresholds around them: some below (never abandoned... unless the bound
// passes them: allowed), the cost itself (a tie: abandoning is right, the cost is not below it),
// some above (must come back exact), 0 (always abandoned unless diverged) and +inf.
void check_thresholds(const Scenario& s, ControllerKind kind, std::int64_t every) {
    const std::size_t n = 40;
    const auto gains = random_gains(kind, n, 11);
    CostEngine exact(s, kind, 2);
    exact.set_early_stop(false);
    std::vector<double> c(n);
    exact.evaluate(gains, c);
    const std::uint64_t full_steps = exact.particle_steps();

    CostEngine engine(s, kind, 2);
    ASSERT_TRUE(engine.early_stop());
    engine.set_early_stop_every(every);
    std::vector<double> thr(n), f(n);
    for (std::size_t i = 0; i < n; ++i) {
        switch (i % 5) {
            case 0:
                thr[i] = c[i] * 0.5;
                break;
            case 1:
                thr[i] = c[i];
                break;
            case 2:
                thr[i] = std::nextafter(c[i], HUGE_VAL);
                break;
            case 3:
                thr[i] = 0.0;
                break;
            default:
                thr[i] = HUGE_VAL;
                break;
        }
    }
    engine.evaluate(gains, thr, f);
    std::size_t abandoned = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (f[i] == CostEngine::kAbandoned) {
            ++abandoned;
            EXPECT_GE(c[i], thr[i])
                << "abandoned although its cost is below the threshold, i=" << i;
        } else {
            EXPECT_TRUE(same_bits(f[i], c[i])) << i << ": " << f[i] << " vs " << c[i];
        }
        if (thr[i] > c[i] || i % 5 == 4) {
            EXPECT_NE(f[i], CostEngine::kAbandoned) << i;
        }
        if (i % 5 == 3 && c[i] != CostEngine::kDivergencePenalty) {
            EXPECT_EQ(f[i], CostEngine::kAbandoned) << "threshold 0 not abandoned, i=" << i;
        }
    }
    EXPECT_EQ(engine.abandoned(), abandoned);
    EXPECT_GE(abandoned, n / 5);
    EXPECT_EQ(engine.evaluations(), n);  // abandoned evaluations count
    EXPECT_LT(engine.particle_steps(), full_steps);
}

}  // namespace

TEST(EarlyStop, MonotoneMetricsOnly) {
    for (Metric m : {Metric::itae, Metric::iae, Metric::ise, Metric::itse, Metric::chattering,
                     Metric::control_energy, Metric::peak_u})
        EXPECT_TRUE(is_monotone_metric(m)) << metric_name(m);
    for (Metric m : {Metric::rmse, Metric::steady_state_error_deg, Metric::settling_time,
                     Metric::overshoot_pct})
        EXPECT_FALSE(is_monotone_metric(m)) << metric_name(m);
}

TEST(EarlyStop, AbandonsOnlyCostsAtOrAboveTheirThreshold) {
    check_thresholds(load("paper-load"), controller_kind("astsmc"), CostEngine::kEarlyStopEvery);
    check_thresholds(load("paper-nominal"), controller_kind("stsmc"), 1);
    // mean over 8 plants (their lanes aggregated in one group), itae + 0.001 chattering
    check_thresholds(load("hardware-robust"), controller_kind("astsmc"), 7);
}

TEST(EarlyStop, MaxAggregateAndSensorAndContinuous) {
    Scenario s = load("hardware-robust");
    s.aggregate = Aggregate::max;
    check_thresholds(s, controller_kind("stsmc"), CostEngine::kEarlyStopEvery);
    Scenario sensed = load("hardware-robust");
    sensed.sensor.present = true;
    sensed.sensor.delay = 1;
    sensed.sensor.quantization = 0.0015;
    check_thresholds(sensed, controller_kind("smc"), 5);
    Scenario cont = load("paper-load");
    cont.mode = SimulationMode::continuous;
    check_thresholds(cont, controller_kind("astsmc"), CostEngine::kEarlyStopEvery);
}

TEST(EarlyStop, OffWhenATermCanDecrease) {
    Scenario s = load("paper-load");
    s.cost.push_back({Metric::overshoot_pct, 0.01});
    CostEngine engine(s, controller_kind("stsmc"), 1);
    EXPECT_FALSE(engine.early_stop_possible());
    const auto gains = random_gains(controller_kind("stsmc"), 8, 5);
    std::vector<double> thr(8, 0.0), f(8), c(8);
    engine.evaluate(gains, thr, f);
    engine.evaluate(gains, c);
    for (std::size_t i = 0; i < 8; ++i) EXPECT_TRUE(same_bits(f[i], c[i])) << i;
    EXPECT_EQ(engine.abandoned(), 0u);
}

TEST(EarlyStop, SessionNeverTakesAnAbandonedValue) {
    // A bounded objective that abandons every row whose threshold is finite.
    opt::Problem p;
    p.lower = {0.0};
    p.upper = {1.0};
    p.objective = [](std::span<const double> x, std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i) f[i] = x[i];
    };
    p.bounded_objective = [](std::span<const double> x, std::span<const double> t,
                             std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i)
            f[i] = std::isfinite(t[i]) ? opt::kAbandoned : x[i];
    };
    for (bool on : {true, false}) {
        opt::RunOptions o;
        o.early_stop = on;
        opt::Session session(p, o, 10);
        std::vector<double> x = {0.5, 0.25}, f(2);
        ASSERT_EQ(session.evaluate(x, f, std::vector<double>{HUGE_VAL, 0.1}), 2u);
        EXPECT_EQ(f[0], 0.5);
        EXPECT_EQ(f[1], on ? opt::kAbandoned : 0.25);
        EXPECT_EQ(session.best_cost(), on ? 0.5 : 0.25);  // never the abandoned row
        EXPECT_EQ(session.evaluations(), 2u);
        EXPECT_EQ(session.abandoned(), on ? 1u : 0u);
        const auto r = session.finish("t");
        ASSERT_EQ(r.history.size(), 1u);
        EXPECT_EQ(r.history[0].best_cost, on ? 0.5 : 0.25);
    }
}

// PSO with and without early stop: the same bits in everything the run reports but wall times.
namespace {

struct Case {
    const char* scenario;
    const char* controller;
};

void expect_same_run(const Scenario& s, const char* controller, const std::string& algo,
                     std::uint64_t seed, int threads, std::uint64_t max_evals,
                     std::optional<double> target, std::uint64_t* abandoned) {
    const ControllerKind kind = controller_kind(controller);
    const auto& info = controller_info(kind);
    opt::Result r[2];
    for (int on = 0; on < 2; ++on) {
        CostEngine engine(s, kind, threads);
        engine.set_early_stop(on == 1);
        opt::Problem problem = app::make_problem(engine, info.lower, info.upper);
        // Early stop alone: with repeated points reused (docs/optimisation.md §9a) a repeat of
        // an abandoned point is abandoned without reaching the engine (tests/test_session_memo).
        problem.memoize = false;
        opt::RunOptions o;
        o.seed = seed;
        o.budget.max_evals = max_evals;
        o.budget.target = target;
        o.early_stop = on == 1;
        r[on] = opt::make_optimizer(algo)->minimize(problem, o);
        if (on == 1) {
            EXPECT_EQ(r[on].abandoned, engine.abandoned());
        }
    }
    const std::string what = std::string(s.name) + "/" + controller + " " + algo + " seed " +
                             std::to_string(seed) + " threads " + std::to_string(threads);
    EXPECT_EQ(r[0].abandoned, 0u);
    *abandoned += r[1].abandoned;
    EXPECT_TRUE(same_bits(r[0].best_cost, r[1].best_cost)) << what;
    EXPECT_EQ(r[0].best_x, r[1].best_x) << what;
    EXPECT_EQ(r[0].evaluations, r[1].evaluations) << what;
    EXPECT_EQ(r[0].stop_reason, r[1].stop_reason) << what;
    ASSERT_EQ(r[0].history.size(), r[1].history.size()) << what;
    for (std::size_t i = 0; i < r[0].history.size(); ++i) {
        const auto &a = r[0].history[i], &b = r[1].history[i];
        EXPECT_EQ(a.iteration, b.iteration) << what;
        EXPECT_EQ(a.evaluations, b.evaluations) << what;
        EXPECT_TRUE(same_bits(a.best_cost, b.best_cost)) << what << " row " << i;
        EXPECT_EQ(a.best_x, b.best_x) << what << " row " << i;
    }
}

// Every preset, two seeds each, 1 and 2 threads, three laws; 300 evaluations (10 swarms) keep
// it to seconds, and one full paper budget per scenario.
void same_runs(const Scenario& s, bool expect_abandoned) {
    std::uint64_t abandoned = 0;
    int k = 0;
    for (const char* controller : {"stsmc", "astsmc", "smc"})
        for (const char* algo : {"pso:paper", "pso:clerc", "pso:linear"})
            for (std::uint64_t seed : {1u, 7u}) {
                const int threads = 1 + (k++ % 2);
                expect_same_run(s, controller, algo, seed, threads, 300, std::nullopt, &abandoned);
            }
    expect_same_run(s, "astsmc", "pso", 3, 2, opt::kPaperBudget, std::nullopt, &abandoned);
    if (expect_abandoned) {
        EXPECT_GT(abandoned, 0u) << s.name << ": the test would be vacuous";
    }
}

}  // namespace

TEST(EarlyStopPso, SameRunOnPaperNominal) { same_runs(load("paper-nominal"), false); }
TEST(EarlyStopPso, SameRunOnPaperLoad) { same_runs(load("paper-load"), true); }
TEST(EarlyStopPso, SameRunOnHardwareRobust) { same_runs(load("hardware-robust"), true); }

TEST(EarlyStopPso, SameStopOnTargetPartialBatchAndContinuous) {
    std::uint64_t abandoned = 0;
    const Scenario s = load("paper-load");
    // a budget that ends inside a swarm, and a target the run reaches
    expect_same_run(s, "stsmc", "pso", 2, 2, 317, std::nullopt, &abandoned);
    expect_same_run(load("hardware-robust"), "astsmc", "pso", 1, 1, 3000, 0.09, &abandoned);
    expect_same_run(s, "stsmc", "pso:clerc>nlopt:LN_SBPLX", 1, 2, 400, std::nullopt, &abandoned);
    Scenario cont = s;
    cont.mode = SimulationMode::continuous;
    expect_same_run(cont, "astsmc", "pso", 4, 2, 240, std::nullopt, &abandoned);
    EXPECT_GT(abandoned, 0u);
}

namespace {

// Thresholds for the rows of `gains` from their exact costs (an engine without early stop on
// `threads`): cost_i · (lo + span · k_i / n), k_i = 7i mod n, so that the factors spread over
// [lo, lo + span) in an order unrelated to i.
std::vector<double> spread_thresholds(const Scenario& s, ControllerKind kind, int threads,
                                      const std::vector<double>& gains, double lo, double span) {
    const std::size_t n = gains.size() / controller_info(kind).dimension();
    CostEngine exact(s, kind, threads);
    exact.set_early_stop(false);
    std::vector<double> c(n);
    exact.evaluate(gains, c);
    std::vector<double> thr(n);
    for (std::size_t i = 0; i < n; ++i) thr[i] = c[i] * (lo + span * ((i * 7) % n) / n);
    return thr;
}

}  // namespace

// The engine groups the vectors of a batch with thresholds by where each ended in the previous
// one (CostEngine::plant_jobs): a batch evaluated after another (so in a new order) gives the
// same bits, abandoned set and particle-steps as the same batch on a fresh engine (no previous
// batch: the natural order), with 1 and 2 threads, on 8 plants (hardware-robust) and 1.
TEST(EarlyStop, RegroupingByThePreviousBatchChangesNoResult) {
    for (const char* name : {"hardware-robust", "paper-load"}) {
        for (int threads : {1, 2}) {
            SCOPED_TRACE(std::string(name) + " threads " + std::to_string(threads));
            const Scenario s = load(name);
            const ControllerKind kind = controller_kind("astsmc");
            const std::size_t n = 30;
            const auto first = random_gains(kind, n, 5), second = random_gains(kind, n, 6);
            // Thresholds that abandon some vectors early and some late: the exact costs scaled
            // by factors from 0.05 to 1.5 (some never abandoned).
            const auto thr = spread_thresholds(s, kind, threads, second, 0.05, 1.45);

            CostEngine fresh(s, kind, threads);
            std::vector<double> f_fresh(n);
            fresh.evaluate(second, thr, f_fresh);

            CostEngine warm(s, kind, threads);
            std::vector<double> f_first(n), f_warm(n), thr_first(n);
            for (std::size_t i = 0; i < n; ++i) thr_first[i] = (i % 3 == 0) ? 0.0 : HUGE_VAL;
            warm.evaluate(first, thr_first, f_first);  // vectors 0, 3, 6, ... stop at once
            const std::uint64_t steps_before = warm.particle_steps();
            const std::uint64_t abandoned_before = warm.abandoned();
            warm.evaluate(second, thr, f_warm);
            for (std::size_t i = 0; i < n; ++i)
                EXPECT_TRUE(same_bits(f_fresh[i], f_warm[i]))
                    << i << ": " << f_fresh[i] << " vs " << f_warm[i];
            EXPECT_EQ(warm.particle_steps() - steps_before, fresh.particle_steps());
            EXPECT_EQ(warm.abandoned() - abandoned_before, fresh.abandoned());
            EXPECT_GT(fresh.abandoned(), 0u);  // the thresholds did abandon some
        }
    }
}

namespace {

// Empty when `a` (merged) has the bits of `b` (the scalar rollout), else the first difference.
std::string merged_difference(const RolloutResult& a, const RolloutResult& b) {
    if (a.diverged != b.diverged || a.diverged_at != b.diverged_at)
        return "diverged " + std::to_string(a.diverged) + "@" + std::to_string(a.diverged_at) +
               " vs " + std::to_string(b.diverged) + "@" + std::to_string(b.diverged_at);
    if (a.diverged) return "";
    for (Metric m : kAllMetrics) {
        const auto x = a.metrics.get(m), y = b.metrics.get(m);
        if (x.has_value() != y.has_value() || (x && !same_bits(*x, *y)))
            return std::string(metric_name(m)) + " differs";
    }
    return "";
}

// rollout_batch's early stop for scenario `s`'s cost, checked every `every` samples (the vectors
// and thresholds left for the caller).
BatchEarlyStop batch_early_stop(const Scenario& s, std::int64_t every) {
    BatchEarlyStop early{};
    early.cost.every = every;
    early.cost.terms = static_cast<int>(s.cost.size());
    for (int t = 0; t < early.cost.terms; ++t) {
        early.cost.metric[t] = s.cost[static_cast<std::size_t>(t)].metric;
        early.cost.weight[t] = s.cost[static_cast<std::size_t>(t)].weight;
    }
    early.cost.mean = s.aggregate == Aggregate::mean;
    early.cost.plants = static_cast<double>(simulated_plants(s).size());
    return early;
}

struct MergeCount {
    std::size_t exact = 0, abandoned = 0, diverged = 0, late = 0;
};

// rollout_batch_merged on every target against two independent references: each job that is not
// abandoned has the bits of the scalar `rollout` of its pair (wherever its lane went), each
// abandoned vector's exact cost (an engine without early stop) is at or above its threshold, and
// the abandonments (job, sample) are those of rollout_batch, whose groups never merge. 37 vectors
// (a part-filled last group), gains in the box and, every 6th vector, out of it (divergence mid-
// run), thresholds from 5 % to 150 % of the exact cost, some +inf and some 0.
void expect_merged_matches_scalar(const Scenario& s, ControllerKind kind, std::int64_t every,
                                  int chunk_checks, MergeCount& count) {
    SCOPED_TRACE(std::string(s.name) + "/" + std::string(controller_name(kind)) + " every " +
                 std::to_string(every) + " chunk " + std::to_string(chunk_checks));
    const std::size_t n = 37;
    const std::size_t dim = controller_info(kind).dimension();
    auto gains = random_gains(kind, n, 19);
    for (std::size_t i = 0; i < n; i += 6)
        for (std::size_t j = 0; j < dim; ++j) gains[i * dim + j] *= -4.0;
    CostEngine exact(s, kind, 1);
    exact.set_early_stop(false);
    std::vector<double> c(n);
    exact.evaluate(gains, c);
    const auto plants = simulated_plants(s);
    std::vector<RolloutJob> jobs;
    std::vector<std::size_t> vector;
    std::vector<double> threshold;
    for (std::size_t i = 0; i < n; ++i) {
        double t = c[i] * (0.05 + 1.45 * static_cast<double>((i * 7) % n) / n);
        if (i % 9 == 4) t = HUGE_VAL;
        if (i % 11 == 3) t = 0.0;
        if (!(t <= CostEngine::kDivergencePenalty)) t = HUGE_VAL;
        for (const auto& p : plants) {
            jobs.push_back({std::span(gains).subspan(i * dim, dim), &p});
            vector.push_back(i);
            threshold.push_back(t);
        }
    }
    BatchEarlyStop early = batch_early_stop(s, every);
    early.vector = vector;
    early.threshold = threshold;
    std::vector<RolloutResult> scalar;
    for (const auto& j : jobs) scalar.push_back(rollout(s, kind, j.gains, *j.plant));
    for (SimdTarget target : available_simd_targets()) {
        SCOPED_TRACE(std::string(simd_target_name(target)));
        ASSERT_EQ(batch_width(target) % static_cast<int>(plants.size()), 0);
        std::vector<RolloutResult> merged(jobs.size()), grouped(jobs.size());
        ASSERT_TRUE(rollout_batch_merged(s, kind, jobs, merged, early, chunk_checks, target));
        rollout_batch(s, kind, jobs, grouped, target, kEveryMetric, &early);
        int mismatches = 0;
        for (std::size_t j = 0; j < jobs.size(); ++j) {
            EXPECT_EQ(merged[j].abandoned_at, grouped[j].abandoned_at) << "job " << j;
            EXPECT_EQ(merged[j].diverged, grouped[j].diverged) << "job " << j;
            if (merged[j].abandoned_at >= 0) {
                EXPECT_GE(c[vector[j]], threshold[j]) << "job " << j;
                continue;
            }
            const std::string d = merged_difference(merged[j], scalar[j]);
            if (!d.empty() && ++mismatches <= 3) ADD_FAILURE() << "job " << j << ": " << d;
        }
        EXPECT_EQ(mismatches, 0);
        for (std::size_t j = 0; j < jobs.size(); ++j) {
            if (merged[j].abandoned_at >= 0) {
                ++count.abandoned;
                if (merged[j].abandoned_at > s.steps / 2) ++count.late;
            } else if (merged[j].diverged) {
                ++count.diverged;
            } else {
                ++count.exact;
            }
        }
    }
}

}  // namespace

// Early stop's merging of still-running lanes across groups (rollout_batch_merged): every law, in
// zoh on one plant (paper-load) and eight (hardware-robust, the mean; and max with a sensor that
// delays and quantises), with a check every 4 or 7 samples and chunks of 1 or 3 checks, so lanes
// move between slots and groups many times.
TEST(EarlyStopMerging, EveryJobHasTheScalarBitsWhereverItsLaneGoes) {
    MergeCount count;
    Scenario sensed = load("hardware-robust");
    sensed.aggregate = Aggregate::max;
    sensed.sensor.present = true;
    sensed.sensor.delay = 3;
    sensed.sensor.quantization = 0.0015;
    for (const auto& info : all_controllers()) {
        expect_merged_matches_scalar(load("paper-load"), info.kind, 4, 1, count);
        expect_merged_matches_scalar(load("hardware-robust"), info.kind, 7, 3, count);
        expect_merged_matches_scalar(sensed, info.kind, 4, 1, count);
    }
    // not vacuous: lanes ended early and late, ran to the end, and diverged
    EXPECT_GT(count.abandoned, 100u);
    EXPECT_GT(count.late, 10u);
    EXPECT_GT(count.exact, 100u);
    EXPECT_GT(count.diverged, 10u);
}

// When a vector is abandoned, against an oracle that knows nothing of early stop: the vector's
// cost so far after sample k is the scenario's cost of the same rollouts cut at k (steps = k:
// every metric early stop reads is a running sum or maximum), aggregated over its plants. Early
// stop must abandon the vector at the first check (k = every, 2·every, ...) where that is at or
// above its threshold, and not before. A weaker bound than the vector's (each plant on its own,
// say) abandons later; a check schedule off by one, earlier or later.
std::int64_t first_check_reaching(const Scenario& s, ControllerKind kind,
                                  std::span<const double> gains, double threshold,
                                  std::int64_t every) {
    const auto plants = simulated_plants(s);
    const auto cost_at = [&](std::int64_t k) {
        Scenario cut = s;
        cut.steps = k;
        std::vector<std::optional<double>> per_plant;
        for (const auto& p : plants) {
            const RolloutResult r = rollout(cut, kind, gains, p);
            per_plant.push_back(r.diverged ? std::nullopt
                                           : std::optional(weighted_cost(cut, r.metrics)));
        }
        return aggregate_costs(cut, per_plant).value();
    };
    // the cost so far never decreases with k: bisect over the checks
    std::int64_t lo = 1, hi = s.steps / every;
    if (cost_at(hi * every) < threshold) return -1;
    while (lo < hi) {
        const std::int64_t mid = (lo + hi) / 2;
        if (cost_at(mid * every) >= threshold)
            hi = mid;
        else
            lo = mid + 1;
    }
    return lo * every;
}

TEST(EarlyStop, AVectorIsAbandonedAtTheFirstCheckItsCostSoFarReachesItsThreshold) {
    Scenario worst = load("hardware-robust");
    worst.aggregate = Aggregate::max;
    const Scenario scenarios[] = {load("hardware-robust"), worst, load("paper-load")};
    std::size_t abandoned = 0, kept = 0;
    for (const Scenario& s : scenarios)
        for (const char* law : {"stsmc", "astsmc"}) {
            const ControllerKind kind = controller_kind(law);
            const auto plants = simulated_plants(s);
            const std::int64_t every = plants.size() == 1 ? 32 : 7;
            SCOPED_TRACE(s.name + "/" + law + (s.aggregate == Aggregate::max ? " (max)" : ""));
            const std::size_t n = 12, dim = controller_info(kind).dimension();
            const auto gains = random_gains(kind, n, 31);
            CostEngine exact(s, kind, 1);
            exact.set_early_stop(false);
            std::vector<double> c(n);
            exact.evaluate(gains, c);
            std::vector<RolloutJob> jobs;
            std::vector<std::size_t> vector;
            std::vector<double> threshold;
            for (std::size_t i = 0; i < n; ++i)
                for (const auto& p : plants) {
                    jobs.push_back({std::span(gains).subspan(i * dim, dim), &p});
                    vector.push_back(i);
                    // from 3 % to 140 % of the exact cost: abandoned early, late and never
                    threshold.push_back(c[i] * (0.03 + 1.37 * static_cast<double>(i) / n));
                }
            BatchEarlyStop early = batch_early_stop(s, every);
            early.vector = vector;
            early.threshold = threshold;
            std::vector<std::int64_t> expected(n, -1);
            for (std::size_t i = 0; i < n; ++i)
                if (c[i] < CostEngine::kDivergencePenalty)  // a diverging vector: not asked here
                    expected[i] =
                        first_check_reaching(s, kind, std::span(gains).subspan(i * dim, dim),
                                             threshold[i * plants.size()], every);
            int targets = 0;
            for (SimdTarget target : available_simd_targets()) {
                // a vector split over two groups gets a weaker bound in each (allowed)
                if (batch_width(target) % static_cast<int>(plants.size()) != 0) continue;
                ++targets;
                SCOPED_TRACE(std::string(simd_target_name(target)));
                std::vector<RolloutResult> results(jobs.size());
                rollout_batch(s, kind, jobs, results, target, kEveryMetric, &early);
                for (std::size_t i = 0; i < n; ++i) {
                    if (!(c[i] < CostEngine::kDivergencePenalty)) continue;
                    for (std::size_t p = 0; p < plants.size(); ++p)
                        EXPECT_EQ(results[i * plants.size() + p].abandoned_at, expected[i])
                            << "vector " << i << " plant " << p;
                    ++(expected[i] >= 0 ? abandoned : kept);
                }
            }
            EXPECT_GT(targets, 0);
        }
    EXPECT_GT(abandoned, 20u);  // not vacuous: both outcomes occur
    EXPECT_GT(kept, 10u);
}

// The engine with and without merging: the same costs, abandonments and particle-steps, on 1
// and 2 threads, on one plant and eight, over two batches (the second split by the first's ends).
TEST(EarlyStopMerging, TheEngineGivesTheSameBatchesWithAndWithout) {
    for (const char* name : {"hardware-robust", "paper-load"})
        for (int threads : {1, 2}) {
            SCOPED_TRACE(std::string(name) + " threads " + std::to_string(threads));
            const Scenario s = load(name);
            const ControllerKind kind = controller_kind("astsmc");
            const std::size_t n = 30;
            const auto first = random_gains(kind, n, 8), second = random_gains(kind, n, 9);
            const auto thr = spread_thresholds(s, kind, threads, first, 0.1, 1.2);
            std::vector<double> f[2][2];
            std::uint64_t steps[2], abandoned[2];
            for (int merge = 0; merge < 2; ++merge) {
                CostEngine engine(s, kind, threads);
                engine.set_early_stop_merging(merge == 1);
                for (int b = 0; b < 2; ++b) {
                    f[merge][b].resize(n);
                    engine.evaluate(b == 0 ? first : second, thr, f[merge][b]);
                }
                steps[merge] = engine.particle_steps();
                abandoned[merge] = engine.abandoned();
            }
            for (int b = 0; b < 2; ++b)
                for (std::size_t i = 0; i < n; ++i)
                    EXPECT_TRUE(same_bits(f[0][b][i], f[1][b][i]))
                        << "batch " << b << " vector " << i;
            EXPECT_EQ(steps[0], steps[1]);
            EXPECT_EQ(abandoned[0], abandoned[1]);
            EXPECT_GT(abandoned[1], 0u);
        }
}

// Two shards of one batch on two threads (MergeShare): one starts a little after the other and is
// done at its first check, then waits; the other (ten groups of paper-load's single-plant jobs,
// never abandoned) hands it groups to run to their end. Every job keeps the scalar rollout's bits
// wherever it ran. Whether a group is handed over depends on the threads' timing: up to five
// tries, each checked, at least one with a handover.
TEST(EarlyStopMerging, AShardOutOfWorkRunsAGroupAnotherHandsIt) {
    const Scenario s = load("paper-load");
    const ControllerKind kind = controller_kind("stsmc");
    const std::size_t dim = controller_info(kind).dimension();
    const auto plants = simulated_plants(s);
    ASSERT_EQ(plants.size(), 1u);
    const std::size_t n = 10 * static_cast<std::size_t>(batch_width()) + 1;
    const auto gains = random_gains(kind, n, 23);
    struct Shard {
        std::vector<RolloutJob> jobs;
        std::vector<std::size_t> vector;
        std::vector<double> threshold;
        std::vector<RolloutResult> results;
        BatchEarlyStop early{};
    } shard[2];
    for (std::size_t i = 0; i < n; ++i) {
        Shard& sh = shard[i == 0 ? 0 : 1];
        sh.jobs.push_back({std::span(gains).subspan(i * dim, dim), &plants[0]});
        sh.vector.push_back(i);
        sh.threshold.push_back(i == 0 ? 0.0 : HUGE_VAL);
    }
    for (Shard& sh : shard) {
        sh.results.resize(sh.jobs.size());
        sh.early.cost.every = 4;
        sh.early.cost.terms = static_cast<int>(s.cost.size());
        for (int t = 0; t < sh.early.cost.terms; ++t) {
            sh.early.cost.metric[t] = s.cost[static_cast<std::size_t>(t)].metric;
            sh.early.cost.weight[t] = s.cost[static_cast<std::size_t>(t)].weight;
        }
        sh.early.cost.mean = s.aggregate == Aggregate::mean;
        sh.early.cost.plants = 1.0;
        sh.early.vector = sh.vector;
        sh.early.threshold = sh.threshold;
    }
    std::vector<RolloutResult> scalar;
    for (const RolloutJob& job : shard[1].jobs)
        scalar.push_back(rollout(s, kind, job.gains, *job.plant));
    std::size_t handed = 0;
    for (int attempt = 0; attempt < 5 && handed == 0; ++attempt) {
        MergeShare share;
        bool ok[2] = {false, false};
        {
            std::atomic<bool> started{false};
            std::jthread other([&] {
                started.store(true);
                ok[1] =
                    rollout_batch_merged(s, kind, shard[1].jobs, shard[1].results, shard[1].early,
                                         8, default_simd_target(), kEveryMetric, nullptr, &share);
            });
            while (!started.load()) std::this_thread::yield();
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
            ok[0] = rollout_batch_merged(s, kind, shard[0].jobs, shard[0].results, shard[0].early,
                                         8, default_simd_target(), kEveryMetric, nullptr, &share);
        }
        EXPECT_TRUE(ok[0] && ok[1]);
        handed = share.groups_handed();
        EXPECT_EQ(shard[0].results[0].abandoned_at, 4);
        int mismatches = 0;
        for (std::size_t j = 0; j < shard[1].jobs.size(); ++j) {
            const std::string d = merged_difference(shard[1].results[j], scalar[j]);
            if (!d.empty() && ++mismatches <= 3) ADD_FAILURE() << "job " << j << ": " << d;
        }
        EXPECT_EQ(mismatches, 0) << "attempt " << attempt << ", " << handed << " groups handed";
    }
    EXPECT_GE(handed, 1u) << "no group was handed over in five tries: the test was vacuous";
}
