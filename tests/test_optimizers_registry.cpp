// Algorithm names (make_optimizer, list_algorithms), the two-stage "A>B" form, and the history
// export of docs/optimisation.md §7 (CSV columns
// iteration,evaluations,wall_time_s,best_cost,<names>; JSON).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "optimizers/history.hpp"
#include "optimizers/optimizer.hpp"

namespace {

constexpr std::size_t kDim = 3;
const std::vector<double> kOpt = {1.25, -2.5, 0.5};

double sphere(const double* x) {
    double s = 0;
    for (std::size_t i = 0; i < kDim; ++i) s += (x[i] - kOpt[i]) * (x[i] - kOpt[i]);
    return s;
}

struct Recorded {
    std::vector<std::vector<double>> points;
    std::vector<std::size_t> batches;
};

opt::Problem problem(Recorded* rec = nullptr, std::vector<std::string> names = {"kp", "ki", "kd"}) {
    opt::Problem p;
    p.lower = {-5, -5, -5};
    p.upper = {5, 5, 5};
    p.names = std::move(names);
    p.objective = [rec](std::span<const double> x, std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i) {
            f[i] = sphere(x.data() + i * kDim);
            if (rec)
                rec->points.emplace_back(x.begin() + static_cast<std::ptrdiff_t>(i * kDim),
                                         x.begin() + static_cast<std::ptrdiff_t>((i + 1) * kDim));
        }
        if (rec) rec->batches.push_back(f.size());
    };
    return p;
}

// ---------------------------------------------------------------------------------------------
// OptRegistry

TEST(OptRegistry, RejectsUnknownNames) {
    for (const std::string bad : {"foo",
                                  "",
                                  "pso:bar",
                                  "pso:",
                                  "pso:paper:x",
                                  "nlopt:LD_MMA",
                                  "nlopt:LD_LBFGS",
                                  "nlopt:GD_STOGO",
                                  "nlopt:",
                                  "nlopt:NOSUCH",
                                  "nlopt:LN_AUGLAG",
                                  "nlopt:AUGLAG",
                                  "nlopt:G_MLSL_LDS",
                                  "nlopt:GN_DIRECT+LN_SBPLX",
                                  "nlopt:LN_BOBYQA+LN_SBPLX",
                                  "nlopt:GN_MLSL_LDS+LD_MMA",
                                  "pso:paper>",
                                  ">nlopt:LN_BOBYQA",
                                  "pso:clerc>nlopt:LN_BOBYQA>pso:paper",
                                  "pso:clerc>foo",
                                  "foo>pso:clerc"}) {
        EXPECT_THROW(opt::make_optimizer(bad), opt::AlgorithmError) << "'" << bad << "'";
    }
}

TEST(OptRegistry, RejectsNloptMethodsThatCannotHonourTheContract) {
    // LN_NEWUOA ignores the box; GN_AGS is not usable in this NLopt build (see
    // test_optimizers_nlopt.cpp).
    for (const std::string bad : {"nlopt:LN_NEWUOA", "nlopt:GN_AGS", "nlopt:GN_MLSL_LDS+LN_NEWUOA",
                                  "pso:clerc>nlopt:LN_NEWUOA"})
        EXPECT_THROW(opt::make_optimizer(bad), opt::AlgorithmError) << bad;
    for (const auto& a : opt::list_algorithms()) {
        EXPECT_NE(a.name, "nlopt:LN_NEWUOA");
        EXPECT_NE(a.name, "nlopt:GN_AGS");
    }
}

TEST(OptRegistry, AcceptsTheNamedAlgorithmsAndNamesThemBack) {
    const std::vector<std::pair<std::string, std::string>> names = {
        {"pso", "pso:paper"},
        {"pso:paper", "pso:paper"},
        {"pso:clerc", "pso:clerc"},
        {"pso:linear", "pso:linear"},
        {"nlopt:GN_DIRECT_L", "nlopt:GN_DIRECT_L"},
        {"nlopt:GN_DIRECT", "nlopt:GN_DIRECT"},
        {"nlopt:GN_CRS2_LM", "nlopt:GN_CRS2_LM"},
        {"nlopt:GN_ISRES", "nlopt:GN_ISRES"},
        {"nlopt:GN_ESCH", "nlopt:GN_ESCH"},
        {"nlopt:GN_MLSL_LDS", "nlopt:GN_MLSL_LDS+LN_BOBYQA"},  // the default local method
        {"nlopt:GN_MLSL_LDS+LN_SBPLX", "nlopt:GN_MLSL_LDS+LN_SBPLX"},
        {"nlopt:LN_BOBYQA", "nlopt:LN_BOBYQA"},
        {"nlopt:LN_NELDERMEAD", "nlopt:LN_NELDERMEAD"},
        {"nlopt:LN_SBPLX", "nlopt:LN_SBPLX"},
        {"nlopt:LN_COBYLA", "nlopt:LN_COBYLA"},
        {"nlopt:LN_NEWUOA_BOUND", "nlopt:LN_NEWUOA_BOUND"},
        {"nlopt:LN_PRAXIS", "nlopt:LN_PRAXIS"},
        {"pso:clerc>nlopt:LN_BOBYQA", "pso:clerc>nlopt:LN_BOBYQA"},
        {"pso>nlopt:GN_MLSL_LDS+LN_SBPLX", "pso:paper>nlopt:GN_MLSL_LDS+LN_SBPLX"},
    };
    for (const auto& [in, out] : names) {
        std::unique_ptr<opt::Optimizer> o;
        ASSERT_NO_THROW(o = opt::make_optimizer(in)) << in;
        EXPECT_EQ(o->name(), out);
        // and the name it gives back builds the same thing
        EXPECT_EQ(opt::make_optimizer(o->name())->name(), out);
    }
}

TEST(OptRegistry, ListContainsTheRequiredAlgorithms) {
    const auto list = opt::list_algorithms();
    std::set<std::string> names;
    for (const auto& a : list) {
        EXPECT_TRUE(names.insert(a.name).second) << "listed twice: " << a.name;
        EXPECT_FALSE(a.summary.empty()) << a.name;
        EXPECT_EQ(a.name.find("nlopt:LD_"), std::string::npos) << "gradient-based: " << a.name;
        EXPECT_EQ(a.name.find("nlopt:GD_"), std::string::npos) << "gradient-based: " << a.name;
        EXPECT_EQ(a.name.find("AUGLAG"), std::string::npos) << a.name;
    }
    for (const std::string n :
         {"pso", "pso:paper", "pso:clerc", "pso:linear", "nlopt:GN_DIRECT_L", "nlopt:GN_DIRECT",
          "nlopt:GN_CRS2_LM", "nlopt:GN_ISRES", "nlopt:GN_ESCH", "nlopt:GN_MLSL_LDS",
          "nlopt:LN_BOBYQA", "nlopt:LN_NELDERMEAD", "nlopt:LN_SBPLX", "nlopt:LN_COBYLA",
          "nlopt:LN_NEWUOA_BOUND", "nlopt:LN_PRAXIS"})
        EXPECT_TRUE(names.count(n)) << "not listed: " << n;
    // "+LN_SBPLX" and "A>B" are forms, not list entries: the list says so in the MLSL summary and
    // in its two-stage line.
    const auto mlsl = std::find_if(list.begin(), list.end(),
                                   [](const auto& a) { return a.name == "nlopt:GN_MLSL_LDS"; });
    ASSERT_NE(mlsl, list.end());
    EXPECT_NE(mlsl->summary.find("+LN_"), std::string::npos);
    // every listed name (except the two-stage pattern) builds and names itself back
    for (const auto& a : list) {
        if (a.name == "A>B") continue;
        std::unique_ptr<opt::Optimizer> o;
        ASSERT_NO_THROW(o = opt::make_optimizer(a.name)) << a.name;
        if (a.name.find("MLSL") == std::string::npos && a.name != "pso") {
            EXPECT_EQ(o->name(), a.name);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// OptTwoStage

TEST(OptTwoStage, FirstStageSpends80PercentThenSecondPolishesItsBest) {
    Recorded rec;
    const auto p = problem(&rec);
    opt::RunOptions o;
    o.seed = 11;
    o.budget.max_evals = 3000;
    const auto r = opt::make_optimizer("pso:clerc>nlopt:LN_BOBYQA")->minimize(p, o);
    EXPECT_EQ(r.algorithm, "pso:clerc>nlopt:LN_BOBYQA");
    EXPECT_LE(r.evaluations, 3000u);
    EXPECT_EQ(r.evaluations, rec.points.size());
    // PSO rows are whole swarms of 30; the NLopt rows that follow are single evaluations.
    std::size_t pso_rows = 0;
    while (pso_rows < rec.batches.size() && rec.batches[pso_rows] == 30) ++pso_rows;
    EXPECT_EQ(pso_rows, 80u);  // 80 swarms: 2400 = 80% of 3000
    ASSERT_EQ(r.history.size(), rec.batches.size());
    for (std::size_t k = pso_rows; k < rec.batches.size(); ++k) ASSERT_EQ(rec.batches[k], 1u) << k;
    const auto& stage1 = r.history[pso_rows - 1];
    EXPECT_EQ(stage1.evaluations, 2400u);
    // the second stage starts at the first stage's best point
    ASSERT_GT(rec.points.size(), 2400u);
    EXPECT_EQ(rec.points[2400], stage1.best_x);
    EXPECT_LE(r.best_cost, stage1.best_cost);
    // ... and polishes it to the optimum
    EXPECT_LT(r.best_cost, 1e-14);
    for (std::size_t j = 0; j < kDim; ++j) EXPECT_NEAR(r.best_x[j], kOpt[j], 1e-7);
    EXPECT_LT(r.best_cost, stage1.best_cost);  // PSO alone is not that precise on 2400 evaluations
}

TEST(OptTwoStage, BudgetNotAMultipleOfTheSwarm) {
    for (std::uint64_t budget : {1000u, 97u, 31u, 2u, 1u}) {
        SCOPED_TRACE("max_evals " + std::to_string(budget));
        Recorded rec;
        const auto p = problem(&rec);
        opt::RunOptions o;
        o.budget.max_evals = budget;
        const auto r = opt::make_optimizer("pso:paper>nlopt:LN_SBPLX")->minimize(p, o);
        EXPECT_EQ(rec.points.size(), budget);  // the local stage restarts until all is spent
        EXPECT_EQ(r.evaluations, budget);
        // the first stage gets floor(0.8·budget), at least 1
        const auto first = std::max<std::uint64_t>(1, budget * 8 / 10);
        std::uint64_t pso_evals = 0;
        std::size_t k = 0;
        for (; k < rec.batches.size() && pso_evals < first; ++k) pso_evals += rec.batches[k];
        EXPECT_EQ(pso_evals, first);
        for (; k < rec.batches.size(); ++k) EXPECT_EQ(rec.batches[k], 1u);
        EXPECT_EQ(r.stop_reason, opt::StopReason::max_evals);
    }
}

TEST(OptTwoStage, DefaultBudgetIsTheFirstStagesDefault) {
    Recorded rec;
    const auto r = opt::make_optimizer("pso:clerc>nlopt:LN_BOBYQA")->minimize(problem(&rec), {});
    EXPECT_EQ(r.evaluations, 3000u);
    EXPECT_EQ(rec.points.size(), 3000u);
}

TEST(OptTwoStage, PsoSecondStageStartsFromTheFirstStagesBest) {
    Recorded rec;
    opt::RunOptions o;
    o.budget.max_evals = 500;
    const auto r = opt::make_optimizer("nlopt:LN_BOBYQA>pso:clerc")->minimize(problem(&rec), o);
    EXPECT_EQ(r.evaluations, 500u);
    // 400 single evaluations, then swarms of 30 (the last one partial: 100 = 3·30 + 10)
    ASSERT_EQ(rec.batches.size(), 404u);
    EXPECT_EQ(rec.batches[400], 30u);
    EXPECT_EQ(rec.batches.back(), 10u);
    // particle 0 of the first swarm is the first stage's best
    EXPECT_EQ(rec.points[400], r.history[399].best_x);
    EXPECT_LE(r.best_cost, r.history[399].best_cost);
}

// ---------------------------------------------------------------------------------------------
// OptHistory

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::string cur;
    std::istringstream in(s);
    while (std::getline(in, cur, sep)) out.push_back(cur);
    if (!s.empty() && s.back() == sep) out.emplace_back();
    return out;
}

opt::Result sample_result(const std::string& algo, std::uint64_t evals) {
    opt::RunOptions o;
    o.budget.max_evals = evals;
    return opt::make_optimizer(algo)->minimize(problem(), o);
}

TEST(OptHistory, CsvHasTheSpecColumnsAndOneLinePerRow) {
    for (const std::string algo : {"pso:clerc", "nlopt:LN_BOBYQA"}) {
        SCOPED_TRACE(algo);
        const auto r = sample_result(algo, 150);
        const std::string csv = opt::history_csv(r);
        ASSERT_FALSE(csv.empty());
        EXPECT_EQ(csv.back(), '\n');
        const auto lines = split(csv.substr(0, csv.size() - 1), '\n');
        ASSERT_EQ(lines.size(), r.history.size() + 1);
        EXPECT_EQ(lines[0], "iteration,evaluations,wall_time_s,best_cost,kp,ki,kd");
        for (std::size_t k = 0; k < r.history.size(); ++k) {
            const auto& row = r.history[k];
            const auto fields = split(lines[k + 1], ',');
            ASSERT_EQ(fields.size(), 4 + kDim) << lines[k + 1];
            EXPECT_EQ(std::stoull(fields[0]), row.iteration);
            EXPECT_EQ(std::stoull(fields[1]), row.evaluations);
            EXPECT_NEAR(std::strtod(fields[2].c_str(), nullptr), row.wall_time_s, 1e-6);
            // costs and gains round-trip exactly
            EXPECT_EQ(std::strtod(fields[3].c_str(), nullptr), row.best_cost);
            for (std::size_t j = 0; j < kDim; ++j)
                EXPECT_EQ(std::strtod(fields[4 + j].c_str(), nullptr), row.best_x[j]);
        }
    }
}

TEST(OptHistory, CsvHeaderNamesTheGainsEvenWithoutRows) {
    // Found while writing these tests: history.cpp took the number of gain columns from
    // r.best_x.size(), 0 when nothing was evaluated, so the header lost the gain names. Fixed.
    std::atomic<bool> cancel{true};
    opt::RunOptions o;
    o.cancel = &cancel;
    const auto r = opt::make_optimizer("pso:paper")->minimize(problem(), o);
    ASSERT_TRUE(r.history.empty());
    EXPECT_EQ(opt::history_csv(r), "iteration,evaluations,wall_time_s,best_cost,kp,ki,kd\n");
}

TEST(OptHistory, JsonParsesWithTheSameRows) {
    for (const std::string algo :
         {"pso:linear", "nlopt:GN_DIRECT_L", "pso:clerc>nlopt:LN_BOBYQA"}) {
        SCOPED_TRACE(algo);
        const auto r = sample_result(algo, 200);
        const auto j = nlohmann::json::parse(opt::history_json(r));
        EXPECT_EQ(j.at("algorithm").get<std::string>(), r.algorithm);
        EXPECT_EQ(j.at("columns").get<std::vector<std::string>>(),
                  (std::vector<std::string>{"iteration", "evaluations", "wall_time_s", "best_cost",
                                            "kp", "ki", "kd"}));
        const auto& rows = j.at("rows");
        ASSERT_EQ(rows.size(), r.history.size());
        const std::string csv = opt::history_csv(r);
        const auto csv_lines =
            split(csv.substr(0, csv.size() - 1), '\n');  // without the final newline
        EXPECT_EQ(csv_lines.size() - 1, rows.size());    // the same number of rows as the CSV
        for (std::size_t k = 0; k < rows.size(); ++k) {
            const auto& row = r.history[k];
            ASSERT_EQ(rows[k].size(), 4 + kDim);
            EXPECT_EQ(rows[k][0].get<std::uint64_t>(), row.iteration);
            EXPECT_EQ(rows[k][1].get<std::uint64_t>(), row.evaluations);
            EXPECT_EQ(rows[k][2].get<double>(), row.wall_time_s);
            EXPECT_EQ(rows[k][3].get<double>(), row.best_cost);
            for (std::size_t c = 0; c < kDim; ++c)
                EXPECT_EQ(rows[k][4 + c].get<double>(), row.best_x[c]);
        }
    }
}

TEST(OptHistory, FormatFollowsThePath) {
    const auto r = sample_result("pso:clerc", 60);
    EXPECT_EQ(opt::history_for_path(r, "out/h.json"), opt::history_json(r));
    EXPECT_EQ(opt::history_for_path(r, "out/h.csv"), opt::history_csv(r));
    EXPECT_EQ(opt::history_for_path(r, "h.json.csv"), opt::history_csv(r));
    EXPECT_NO_THROW({
        const auto j = nlohmann::json::parse(opt::history_for_path(r, "x.json"));
        EXPECT_TRUE(j.contains("rows"));
    });
}

TEST(OptHistory, ReportsNameTheAlgorithmAndStopReason) {
    const auto r = sample_result("pso:clerc", 60);
    const std::string brief = r.brief_report();
    EXPECT_NE(brief.find("pso:clerc"), std::string::npos) << brief;
    EXPECT_NE(brief.find("60"), std::string::npos) << brief;
    EXPECT_NE(brief.find("max_evals"), std::string::npos) << brief;
    EXPECT_NE(brief.find("kp="), std::string::npos) << brief;
    const std::string full = r.full_report();
    EXPECT_EQ(full.rfind(brief, 0), 0u);
    EXPECT_NE(full.find("history rows 2"), std::string::npos) << full;
    EXPECT_EQ(opt::stop_reason_name(opt::StopReason::time_limit), "time_limit");
    EXPECT_EQ(opt::stop_reason_name(opt::StopReason::target), "target");
    EXPECT_EQ(opt::stop_reason_name(opt::StopReason::interrupted), "interrupted");
    EXPECT_EQ(opt::stop_reason_name(opt::StopReason::converged), "converged");
    EXPECT_EQ(opt::stop_reason_name(opt::StopReason::max_evals), "max_evals");
}

}  // namespace
