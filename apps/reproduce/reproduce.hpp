#pragma once
// `tuner reproduce`: the paper's Tables 3-5 and Figures 3-12 regenerated beside what the project
// finds, as report.md (+ report.json, CSV data, gnuplot scripts and PNGs) in one folder.
#include <atomic>
#include <string>

#include "optimizers/optimizer.hpp"

namespace pendulum::app {

struct ReproduceOptions {
    std::string out_dir = "reproduce-out";
    std::size_t seeds = 5;
    std::uint64_t max_evals = opt::kPaperBudget;  // the paper's 30 × 100
    int threads = 0;
    bool quiet = false;
};

// Returns the exit code (0, or 130/143 when interrupted: the report is still written).
int run_reproduce(const ReproduceOptions& options, const std::atomic<bool>* cancel);

}  // namespace pendulum::app
