// docs/optimisation.md §3, seeding: the same algorithm, seed, problem and budget give bit-identical
// best gains, best cost and history (wall times aside) whatever the number of threads. The
// objective here evaluates its batch on 1, 2 or 3 std::threads (each writing its own rows by
// index), and one run happens on a freshly started thread (NLopt keeps its random generator per
// thread).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "optimizers/optimizer.hpp"

namespace {

constexpr std::size_t kDim = 3;

double rastrigin(const double* x) {
    double s = 10.0 * kDim;
    for (std::size_t i = 0; i < kDim; ++i) {
        const double z = x[i] - (0.8 - 0.55 * static_cast<double>(i));
        s += z * z - 10 * std::cos(2 * std::numbers::pi * z);
    }
    return s;
}

opt::Problem threaded_problem(unsigned threads) {
    opt::Problem p;
    p.lower = {-5, -4, -3};
    p.upper = {5, 6, 3};
    p.names = {"kp", "ki", "kd"};
    p.objective = [threads](std::span<const double> x, std::span<double> f) {
        const std::size_t n = f.size();
        auto work = [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i) f[i] = rastrigin(x.data() + i * kDim);
        };
        if (threads <= 1) {
            work(0, n);
            return;
        }
        std::vector<std::thread> pool;
        const std::size_t chunk = (n + threads - 1) / threads;
        // interleave the chunks so the threads finish in varying order
        for (unsigned t = 0; t < threads; ++t) {
            const std::size_t b = std::min(n, (threads - 1 - t) * chunk),
                              e = std::min(n, b + chunk);
            if (b < e) pool.emplace_back(work, b, e);
        }
        for (auto& th : pool) th.join();
    };
    return p;
}

opt::Result run(const std::string& algo, unsigned threads, std::uint64_t seed,
                std::uint64_t max_evals) {
    const opt::Problem p = threaded_problem(threads);
    opt::RunOptions o;
    o.seed = seed;
    o.budget.max_evals = max_evals;
    return opt::make_optimizer(algo)->minimize(p, o);
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_identical(const opt::Result& a, const opt::Result& b) {
    ASSERT_EQ(a.history.size(), b.history.size());
    EXPECT_EQ(a.evaluations, b.evaluations);
    EXPECT_EQ(a.stop_reason, b.stop_reason);
    EXPECT_TRUE(same_bits(a.best_cost, b.best_cost)) << a.best_cost << " vs " << b.best_cost;
    ASSERT_EQ(a.best_x.size(), b.best_x.size());
    for (std::size_t j = 0; j < a.best_x.size(); ++j)
        EXPECT_TRUE(same_bits(a.best_x[j], b.best_x[j])) << "best_x " << j;
    for (std::size_t k = 0; k < a.history.size(); ++k) {
        const auto &ra = a.history[k], &rb = b.history[k];
        ASSERT_EQ(ra.iteration, rb.iteration) << "row " << k;
        ASSERT_EQ(ra.evaluations, rb.evaluations) << "row " << k;
        ASSERT_TRUE(same_bits(ra.best_cost, rb.best_cost))
            << "row " << k << ": " << ra.best_cost << " vs " << rb.best_cost;
        ASSERT_EQ(ra.best_x.size(), rb.best_x.size());
        for (std::size_t j = 0; j < ra.best_x.size(); ++j)
            ASSERT_TRUE(same_bits(ra.best_x[j], rb.best_x[j])) << "row " << k;
    }
}

const std::vector<std::string> kAlgorithms = {
    "pso:paper",
    "pso:clerc",
    "pso:linear",
    "nlopt:GN_DIRECT_L",
    "nlopt:GN_DIRECT",
    "nlopt:GN_DIRECT_L_RAND",
    "nlopt:GN_CRS2_LM",
    "nlopt:GN_ISRES",
    "nlopt:GN_ESCH",
    "nlopt:GN_MLSL",
    "nlopt:GN_MLSL_LDS",
    "nlopt:GN_MLSL_LDS+LN_SBPLX",
    "nlopt:LN_BOBYQA",
    "nlopt:LN_NELDERMEAD",
    "nlopt:LN_SBPLX",
    "nlopt:LN_COBYLA",
    "nlopt:LN_NEWUOA_BOUND",
    "nlopt:LN_PRAXIS",
    "pso:clerc>nlopt:LN_BOBYQA",
    "nlopt:GN_ISRES>nlopt:LN_PRAXIS",
    "auto",
    "pagmo:cmaes",
    "pagmo:xnes",
    "pagmo:sade",
    "pagmo:de",
    "pagmo:de1220",
    "pagmo:pso",
    "pagmo:pso_gen",
    "pagmo:gwo",
    "pagmo:bee_colony",
    "pagmo:sga",
    "pagmo:sa",
    "pagmo:compass_search",
    "pagmo:cmaes>nlopt:LN_BOBYQA",
};

// Every algorithm of kAlgorithms, dealt to four tests (the k-th takes every fourth name from k),
// so that test runs in parallel (ctest -j, the sanitizer passes' shards) share them out: it is the
// longest unit test otherwise (34 s under ASan).
void same_history_whatever_the_threads(std::size_t part) {
    ASSERT_GE(kAlgorithms.size(), 4u);
    for (std::size_t i = part; i < kAlgorithms.size(); i += 4) {
        const std::string& algo = kAlgorithms[i];
        SCOPED_TRACE(algo);
        const std::uint64_t budget = algo.find("NEWUOA") != std::string::npos ? 300 : 900;
        const opt::Result a = run(algo, 1, 42, budget);
        const opt::Result b = run(algo, 1, 42, budget);
        const opt::Result c = run(algo, 2, 42, budget);
        opt::Result d;
        std::thread([&] { d = run(algo, 3, 42, budget); }).join();  // a thread NLopt has not seen
        ASSERT_GT(a.evaluations, 0u);
        {
            SCOPED_TRACE("same thread count, twice");
            expect_identical(a, b);
        }
        {
            SCOPED_TRACE("1 vs 2 threads");
            expect_identical(a, c);
        }
        {
            SCOPED_TRACE("1 thread vs 3 threads on another thread");
            expect_identical(a, d);
        }
    }
}

TEST(OptDeterminism, SameSeedSameHistoryWhateverTheThreadsPart1) {
    same_history_whatever_the_threads(0);
}
TEST(OptDeterminism, SameSeedSameHistoryWhateverTheThreadsPart2) {
    same_history_whatever_the_threads(1);
}
TEST(OptDeterminism, SameSeedSameHistoryWhateverTheThreadsPart3) {
    same_history_whatever_the_threads(2);
}
TEST(OptDeterminism, SameSeedSameHistoryWhateverTheThreadsPart4) {
    same_history_whatever_the_threads(3);
}

TEST(OptDeterminism, AnotherRunInBetweenDoesNotLeakState) {
    for (const std::string algo :
         {"pso:clerc", "nlopt:GN_CRS2_LM", "nlopt:GN_ISRES", "nlopt:LN_PRAXIS", "nlopt:GN_MLSL"}) {
        SCOPED_TRACE(algo);
        const opt::Result a = run(algo, 1, 5, 500);
        (void)run(algo, 1, 6, 700);
        (void)run("nlopt:GN_ESCH", 1, 99, 300);
        const opt::Result b = run(algo, 1, 5, 500);
        expect_identical(a, b);
    }
}

TEST(OptDeterminism, TheSeedMatters) {
    // Stochastic methods must actually use the seed: another seed gives another history.
    // (DIRECT is deterministic and MLSL_LDS uses a low-discrepancy sequence: not listed. Nor is
    // LN_PRAXIS: its first run starts at the box centre and here spends the whole budget without
    // needing a random step, so the seed has nothing to change.)
    for (const std::string algo :
         {"pso:paper", "pso:clerc", "pso:linear", "nlopt:GN_CRS2_LM", "nlopt:GN_ISRES",
          "nlopt:GN_ESCH", "nlopt:GN_MLSL", "nlopt:LN_BOBYQA"}) {
        SCOPED_TRACE(algo);
        const opt::Result a = run(algo, 1, 1, 900);
        const opt::Result b = run(algo, 1, 2, 900);
        bool differs = a.history.size() != b.history.size();
        for (std::size_t k = 0; !differs && k < a.history.size(); ++k)
            differs = a.history[k].best_x != b.history[k].best_x;
        EXPECT_TRUE(differs);
    }
}

}  // namespace
