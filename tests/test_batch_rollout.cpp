// The batched rollout against the scalar one: the same kernel at two widths, so every result must
// be bit-identical (docs/model.md §9.3's "two paths of one program", at its strictest), on every
// canonical scenario, at the paper's gains and at seeded random gains, on every instruction set
// this CPU runs. Also the project's sine against libm, and the cost engine's determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "core/batch_rollout.hpp"
#include "core/cost_engine.hpp"
#include "core/lanes_simd.hpp"
#include "core/simulator.hpp"
#include "core/sine.hpp"
#include "unit_fixtures.hpp"

using namespace pendulum;

namespace {

const char* const kScenarios[] = {"paper-nominal", "paper-load", "tracking", "hardware-robust"};
// Every law of the registry.
std::vector<ControllerKind> all_kinds() {
    std::vector<ControllerKind> k;
    for (const auto& c : all_controllers()) k.push_back(c.kind);
    return k;
}
const std::vector<ControllerKind> kControllers = all_kinds();

using unit::load;
using unit::random_gains;
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_bits(const std::optional<double>& a, const std::optional<double>& b) {
    return a.has_value() == b.has_value() && (!a || same_bits(*a, *b));
}

// Empty when equal to the last bit, else the first difference.
std::string difference(const RolloutResult& a, const RolloutResult& b) {
    if (a.diverged != b.diverged || a.diverged_at != b.diverged_at)
        return "diverged " + std::to_string(a.diverged) + "@" + std::to_string(a.diverged_at) +
               " vs " + std::to_string(b.diverged) + "@" + std::to_string(b.diverged_at);
    if (a.diverged) return "";
    for (Metric m : kAllMetrics)
        if (!same_bits(a.metrics.get(m), b.metrics.get(m)))
            return std::string(metric_name(m)) + " differs";
    return "";
}

// Every (gain vector, plant) job of `gains` on `plants` (which the jobs point into).
std::vector<RolloutJob> jobs_for(const std::vector<double>& gains, std::size_t dim,
                                 const std::vector<PlantParams>& plants) {
    std::vector<RolloutJob> jobs;
    for (std::size_t i = 0; i < gains.size() / dim; ++i)
        for (const auto& p : plants) jobs.push_back({std::span(gains).subspan(i * dim, dim), &p});
    return jobs;
}

// Runs all jobs batched on every available target and checks each against `rollout`.
void expect_batch_matches_scalar(const Scenario& s, ControllerKind kind,
                                 const std::vector<double>& gains, const std::string& what) {
    const auto plants = simulated_plants(s);
    const auto jobs = jobs_for(gains, controller_info(kind).dimension(), plants);
    std::vector<RolloutResult> scalar;
    for (const auto& j : jobs) scalar.push_back(rollout(s, kind, j.gains, *j.plant));
    for (SimdTarget target : available_simd_targets()) {
        std::vector<RolloutResult> batched(jobs.size());
        rollout_batch(s, kind, jobs, batched, target);
        int mismatches = 0;
        for (std::size_t i = 0; i < jobs.size(); ++i) {
            const std::string d = difference(scalar[i], batched[i]);
            if (!d.empty() && ++mismatches <= 3)
                ADD_FAILURE() << what << " " << controller_name(kind) << " on " << s.name << ", "
                              << simd_target_name(target) << ", job " << i << ": " << d;
        }
        EXPECT_EQ(mismatches, 0) << what << " " << controller_name(kind) << " on " << s.name;
    }
}

// Distance in units in the last place, over the ordered integers of the doubles.
std::int64_t ulp_distance(double a, double b) {
    if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b) ? 0 : INT64_MAX;
    auto ordered = [](double x) {
        std::int64_t i;
        std::memcpy(&i, &x, sizeof i);
        return i < 0 ? std::numeric_limits<std::int64_t>::min() - i : i;
    };
    const std::int64_t d = ordered(a) - ordered(b);
    return d < 0 ? -d : d;
}

using S = simd::Lanes<1>;
using S8 = simd::Lanes<8>;

}  // namespace

TEST(BatchSine, WithinOneUlpOfLibmOnAMillionPoints) {
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> narrow(-10.0, 10.0);
    std::int64_t worst_sin = 0, worst_cos = 0;
    double worst_at = 0;
    for (int i = 0; i < 1'000'000; ++i) {
        const double x = narrow(rng);
        const std::int64_t ds = ulp_distance(simd::sine<S>(x), std::sin(x));
        if (ds > worst_sin) worst_sin = ds, worst_at = x;
        worst_cos = std::max(worst_cos, ulp_distance(simd::cosine<S>(x), std::cos(x)));
    }
    EXPECT_LE(worst_sin, 1) << "at x = " << worst_at;
    EXPECT_LE(worst_cos, 1);
}

TEST(BatchSine, WithinOneUlpOfLibmOverAWideRange) {
    // log-uniform magnitudes from 1e-300 to 1e6 (the fast path ends at 2^16), and the doubles
    // next to multiples of π/2, where the one-step reduction would cancel.
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> exponent(-300.0, 6.0);
    std::int64_t worst = 0;
    for (int i = 0; i < 200'000; ++i) {
        const double x = (i % 2 ? -1.0 : 1.0) * std::pow(10.0, exponent(rng));
        worst = std::max({worst, ulp_distance(simd::sine<S>(x), std::sin(x)),
                          ulp_distance(simd::cosine<S>(x), std::cos(x))});
    }
    for (int k = 1; k < 50'000; ++k) {
        double x = k * (std::numbers::pi / 2);
        for (int step = 0; step < 4; ++step) x = std::nextafter(x, 0.0);
        for (int step = 0; step < 8; ++step, x = std::nextafter(x, HUGE_VAL))
            worst = std::max({worst, ulp_distance(simd::sine<S>(x), std::sin(x)),
                              ulp_distance(simd::cosine<S>(x), std::cos(x))});
    }
    EXPECT_LE(worst, 1);
}

TEST(BatchSine, SpecialValues) {
    const double inf = std::numeric_limits<double>::infinity();
    EXPECT_TRUE(std::isnan(simd::sine<S>(std::nan(""))));
    EXPECT_TRUE(std::isnan(simd::sine<S>(inf)));
    EXPECT_TRUE(std::isnan(simd::sine<S>(-inf)));
    EXPECT_TRUE(std::isnan(simd::cosine<S>(inf)));
    EXPECT_TRUE(same_bits(simd::sine<S>(0.0), 0.0));
    EXPECT_TRUE(same_bits(simd::sine<S>(-0.0), -0.0));  // the sign of zero is kept
    EXPECT_EQ(simd::cosine<S>(0.0), 1.0);
    EXPECT_EQ(simd::cosine<S>(-0.0), 1.0);
    for (double tiny : {5e-324, -5e-324, 1e-310, 1e-200})  // sin x = x below 2^-26
        EXPECT_TRUE(same_bits(simd::sine<S>(tiny), tiny)) << tiny;
    for (double big : {65536.0, 65537.0, 1e5, 1e22, -1e22, 1e300, 1.7976931348623157e308})
        EXPECT_LE(ulp_distance(simd::sine<S>(big), std::sin(big)), 1) << big;
}

TEST(BatchSine, EveryPackWidthGivesTheScalarBits) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> wide(-100.0, 100.0);
    const double specials[] = {0.0,    -0.0, std::nan(""), HUGE_VAL, 1e300, std::numbers::pi / 2,
                               5e-324, -7.0};
    for (int trial = 0; trial < 20'000; ++trial) {
        S8::D x = S8::splat(0);
        for (int i = 0; i < 8; ++i)
            S8::set_lane(x, i, trial < 1 ? specials[i] : wide(rng) * (i % 2 ? 0.01 : 1.0));
        const S8::D s = simd::sine<S8>(x), c = simd::cosine<S8>(x);
        for (int i = 0; i < 8; ++i) {
            const double xi = S8::lane(x, i);
            ASSERT_TRUE(same_bits(S8::lane(s, i), simd::sine<S>(xi)) ||
                        (std::isnan(xi) && std::isnan(S8::lane(s, i))))
                << xi;
            ASSERT_TRUE(same_bits(S8::lane(c, i), simd::cosine<S>(xi)) ||
                        (std::isnan(xi) && std::isnan(S8::lane(c, i))))
                << xi;
        }
    }
}

TEST(BatchRollout, MatchesScalarBitForBitAtTheExampleGains) {
    for (const char* name : kScenarios)
        for (ControllerKind kind : kControllers)
            expect_batch_matches_scalar(load(name), kind, controller_info(kind).example_gains,
                                        "example gains");
}

// Under AddressSanitizer every 32- and 64-byte vector load and store becomes a library call, and
// this test alone took 536 s of the sanitizer pass (ctest's limit there is 900 s). The bits are
// checked at 100 vectors per controller and scenario in the normal build; the sanitizer build is
// there for memory errors, for which 25 vectors (several full batches and a partial one on every
// target) suffice.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr std::size_t kRandomVectors = 25;
#else
constexpr std::size_t kRandomVectors = 100;
#endif

TEST(BatchRollout, MatchesScalarBitForBitAtRandomGainsPerController) {
    for (const char* name : kScenarios) {
        const Scenario s = load(name);
        for (ControllerKind kind : kControllers)
            expect_batch_matches_scalar(
                s, kind, random_gains(kind, kRandomVectors, 2024 + static_cast<unsigned>(kind)),
                "random gains");
    }
}

TEST(BatchRollout, DivergingLanesLeaveTheOthersAsTheyWouldBeAlone) {
    // Alternate gains that diverge at once (negative gains push the pendulum away) with healthy
    // ones; each lane must give what it gives alone, in a batch of its own copies.
    const Scenario s = load("paper-nominal");
    const ControllerKind kind = controller_kind("astsmc");
    const std::vector<double> healthy = controller_info(kind).paper_gains;  // Table 3
    const std::vector<double> wild{-20, -50, -50, 0.1};
    std::vector<double> gains;
    for (int i = 0; i < 13; ++i) {
        const auto& g = (i % 3 == 1) ? wild : healthy;
        gains.insert(gains.end(), g.begin(), g.end());
        gains.back() += 1e-3 * i;  // distinct n per lane
    }
    const std::vector<PlantParams> plants{s.plant};
    const auto jobs = jobs_for(gains, 4, plants);
    for (SimdTarget target : available_simd_targets()) {
        std::vector<RolloutResult> mixed(jobs.size());
        rollout_batch(s, kind, jobs, mixed, target);
        int diverged = 0;
        for (std::size_t i = 0; i < jobs.size(); ++i) {
            std::vector<RolloutResult> alone(1);
            rollout_batch(s, kind, std::span(jobs).subspan(i, 1), alone, target);
            EXPECT_EQ(difference(mixed[i], alone[0]), "")
                << "job " << i << " " << simd_target_name(target);
            EXPECT_EQ(difference(mixed[i], rollout(s, kind, jobs[i].gains, s.plant)), "")
                << "job " << i;
            diverged += mixed[i].diverged;
        }
        EXPECT_EQ(diverged, 4);  // i = 1, 4, 7, 10
        EXPECT_TRUE(mixed[1].diverged);
        EXPECT_GT(mixed[1].diverged_at, 0);
        EXPECT_FALSE(mixed[0].diverged);
    }
}

TEST(BatchRollout, AnAllDivergedBatchStopsAndReportsEachLane) {
    const Scenario s = load("paper-load");
    std::vector<double> wild;
    for (int i = 0; i < 9; ++i) wild.insert(wild.end(), {-20.0 - i, -50.0, -50.0});
    const std::vector<PlantParams> plants{s.plant};
    const auto jobs = jobs_for(wild, 3, plants);
    for (SimdTarget target : available_simd_targets()) {
        std::vector<RolloutResult> batched(jobs.size());
        rollout_batch(s, controller_kind("stsmc"), jobs, batched, target);
        for (std::size_t i = 0; i < jobs.size(); ++i) {
            EXPECT_TRUE(batched[i].diverged);
            EXPECT_EQ(difference(batched[i],
                                 rollout(s, controller_kind("stsmc"), jobs[i].gains, s.plant)),
                      "");
        }
    }
}

TEST(BatchRollout, AJobsResultDoesNotDependOnItsPositionInTheBatch) {
    const Scenario s = load("hardware-robust");
    const auto gains = random_gains(controller_kind("stsmc"), 3, 11);
    const auto plants = simulated_plants(s);
    auto jobs = jobs_for(gains, 3, plants);  // 24 jobs
    std::vector<RolloutResult> in_order(jobs.size()), reversed(jobs.size());
    rollout_batch(s, controller_kind("stsmc"), jobs, in_order);
    std::reverse(jobs.begin(), jobs.end());
    rollout_batch(s, controller_kind("stsmc"), std::span(jobs).subspan(1),
                  std::span(reversed).subspan(1));
    rollout_batch(s, controller_kind("stsmc"), std::span(jobs).first(1),
                  std::span(reversed).first(1));
    for (std::size_t i = 0; i < jobs.size(); ++i)
        EXPECT_EQ(difference(in_order[i], reversed[jobs.size() - 1 - i]), "") << i;
}

TEST(BatchRollout, RejectsAnUnknownController) {
    const Scenario s = load("paper-nominal");
    const std::vector<double> g{1.0, 1.0};
    const RolloutJob job{g, &s.plant};
    std::vector<RolloutResult> r(1);
    const auto unknown = ControllerKind{static_cast<std::uint8_t>(all_controllers().size())};
    EXPECT_THROW(rollout_batch(s, unknown, std::span(&job, 1), r), std::invalid_argument);
}

TEST(BatchCostEngine, BitIdenticalToTheScalarScenarioCostForAnyThreadCount) {
    // 37 gain vectors: groups of 8 do not divide the jobs of paper-nominal (37) nor line up with
    // the gain vectors of hardware-robust (8 variants each, 296 jobs).
    for (const char* name : {"paper-nominal", "hardware-robust", "tracking"}) {
        const Scenario s = load(name);
        for (ControllerKind kind : kControllers) {
            const std::size_t dim = controller_info(kind).dimension();
            const auto gains = random_gains(kind, 37, 5);
            std::vector<std::vector<double>> costs;
            for (int threads : {1, 2}) {
                CostEngine engine(s, kind, threads);
                costs.emplace_back(37);
                engine.evaluate(gains, costs.back());
            }
            for (std::size_t t = 1; t < costs.size(); ++t)
                EXPECT_EQ(std::memcmp(costs[0].data(), costs[t].data(), 37 * sizeof(double)), 0)
                    << name << " " << controller_name(kind);
            for (std::size_t i = 0; i < 37; ++i) {
                const auto c =
                    evaluate_scenario(s, kind, std::span(gains).subspan(i * dim, dim)).cost;
                const double expected =
                    c && std::isfinite(*c) ? *c : CostEngine::kDivergencePenalty;
                EXPECT_TRUE(same_bits(costs[0][i], expected))
                    << name << " " << controller_name(kind) << " #" << i << ": " << costs[0][i]
                    << " vs " << expected;
            }
        }
    }
}
