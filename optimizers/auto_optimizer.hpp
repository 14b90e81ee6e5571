#pragma once
// "auto": the project's own method for tuning boxes (README "The auto method"). In a view of the
// box that is logarithmic for gains whose box spans decades: a screening sample, then tournaments
// of CMA-ES runs (successive halving, restarts with a growing population, alternately in a
// linear view) started in distinct good regions of what was seen so far, a polish by CMA-ES
// restarts from the best point, and a final sampling around it with steps of every scale. Knows
// nothing of the problem but its box.
#include "optimizers/optimizer.hpp"

namespace opt {

struct AutoOptions {
    // Share of the budget spent on the screening sample (at least 4·(d + 1) points).
    double screen_fraction = 0.1;
    // Share of the screening points put on a face of the box (one random gain at a bound).
    double screen_face_share = 0.3;
    // Share of the budget kept for the end: the polish (CMA-ES restarts from the best point),
    // of which sample_fraction (of the whole budget) goes to the final sampling around it.
    double polish_fraction = 0.4;
    double sample_fraction = 0.2;
    // CMA-ES runs raced side by side in a tournament (fewer when the budget is small).
    std::size_t runs = 8;
    // Population of the first CMA-ES run: max(min_population, 4 + floor(3 ln d)).
    std::size_t min_population = 8;
    // Each restart multiplies the population by this (IPOP).
    double population_growth = 2.0;
    // Initial step of a run, as a fraction of the (transformed) box.
    double initial_step = 0.25;
    // Initial step and population of the polish runs (the step halves at each restart).
    double polish_step = 0.1;
    std::size_t polish_population = 16;
    // The final sampling: batches of sample_batch points around the best point, each moved by
    // a step drawn log-uniformly from [sample_min_step, sample_max_step] (in the cube), along
    // one random gain (share sample_one_gain) or along all; the best point moves to any better
    // one.
    std::size_t sample_batch = 32;
    double sample_min_step = 1e-9;
    double sample_max_step = 0.1;
    double sample_one_gain = 0.5;
    // A gain is searched in log coordinates when its box is [lo, hi] with lo >= 0 and
    // hi >= log_span · lo (lo = 0 included); for lo = 0 (or nearly) the log scale starts at
    // log_floor · hi.
    double log_span = 100.0;
    double log_floor = 1e-4;
    // When some gain has a log scale, a linear view of the box hedges against the log view's
    // bias towards small gains: restart tournaments alternate between the log view and it (the
    // first tournament is in the log view), and screen_linear_share of the screening points are
    // mapped through it.
    bool restart_views = true;
    double screen_linear_share = 0.25;
    // A run ends when its best improved by less than this (relative) over its last
    // 10 + ceil(30 d / lambda) generations, or when its step falls under step_tolerance.
    double stagnation_rel = 1e-5;
    double step_tolerance = 1e-9;
    std::uint64_t default_max_evals = kPaperBudget;
};

class AutoOptimizer final : public Optimizer {
  public:
    explicit AutoOptimizer(AutoOptions options = {});
    std::string name() const override { return "auto"; }
    std::uint64_t default_max_evals(std::size_t) const override {
        return options_.default_max_evals;
    }
    void run(Session& session) const override;
    const AutoOptions& options() const { return options_; }

  private:
    AutoOptions options_;
};

}  // namespace opt
