#pragma once
// A suite run's statistics as plain numbers (suite_statistics), and their two renderings:
// summary.json (statistics_json) and summary.md (statistics_markdown). A new statistic is a
// field here, computed in suite_statistics and written by both renderers.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "optimizers/stats.hpp"

namespace pendulum::app {

struct SuiteRun;

// One target of one (problem, algorithm): the fraction of runs that reached it and the expected
// running time (COCO's ERT; infinite when no run reached it).
struct TargetStats {
    double offset = 0, target = 0;
    double success_rate = 0, ert = 0;
};

struct AlgorithmStats {
    std::string algorithm;
    bool reference = false;
    std::size_t runs = 0;           // that made at least one evaluation
    std::size_t finished_runs = 0;  // of those, ended by their budget or target
    // Unset when no run made an evaluation: nothing else below is then meaningful.
    std::optional<double> median;
    double p10 = 0, p90 = 0, best = 0, worst = 0;  // final costs
    std::vector<TargetStats> targets;              // one per target offset
    double median_us_per_eval = 0;
    // The two-sided Mann–Whitney test of the final costs against the reference's, and its p
    // Holm-adjusted over the algorithms tested on the problem; unset for the reference itself.
    std::optional<opt::stats::MannWhitneyResult> test;
    double p_holm = 0;
    // Among the problem's algorithms by significance groups (significance_ranks; 1 = best).
    double rank = 0;
};

struct ProblemStats {
    std::string id, scenario_path;
    double best_found = 0;  // over every run of the problem (infinite: none evaluated)
    std::optional<double> best_known;
    std::vector<double> targets;
    std::vector<AlgorithmStats> algorithms;  // in the suite's order
};

struct RankingEntry {
    std::string algorithm;
    double mean_rank = 0;
};

struct SuiteStats {
    std::string suite, description, reference;
    std::uint64_t max_evals = 0;
    std::vector<std::uint64_t> seeds;
    std::vector<double> target_offsets;
    std::vector<std::string> algorithms;
    std::size_t runs = 0, unfinished_runs = 0;
    double wall_time_s = 0;
    bool hit_time_limit = false, interrupted = false;
    std::vector<std::string> lost_ranks;  // compare under mpirun: "rank 1 on node-b", each lost
    std::size_t lost_runs = 0;            // runs marked lost (their rank was lost before sending)
    std::vector<ProblemStats> problems;
    std::vector<RankingEntry> ranking;  // best mean rank first (ties in the suite's order)
};

// Per algorithm (its final costs; empty: no run), the rank by significance groups: sorted by
// median (within rel_tol: tied), a group is the first unplaced algorithm and those after it whose
// costs a two-sided Mann–Whitney test (p >= 0.05) does not tell from the leader's; the group
// shares the mean of its places. So 3 seeds against 3, whose smallest exact p is 0.1, never
// separate, and two medians that differ in the 12th digit share a place.
std::vector<double> significance_ranks(const std::vector<std::vector<double>>& costs,
                                       double rel_tol);

SuiteStats suite_statistics(const SuiteRun& run);
nlohmann::ordered_json statistics_json(const SuiteStats& stats);
std::string statistics_markdown(const SuiteStats& stats);

}  // namespace pendulum::app
