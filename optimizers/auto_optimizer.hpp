#pragma once
// "auto": the project's own method for tuning boxes (README "The auto method"). A screening
// sample, then restarted CMA-ES runs with a growing population in two views of the box (linear,
// and logarithmic for gains whose box spans decades), each started in an unexplored good region
// of what was seen so far, and a final polish around the best point. Knows nothing of the
// problem but its box.
#include "optimizers/optimizer.hpp"

namespace opt {

struct AutoOptions {
    // Share of the budget spent on the screening sample (at least 4·(d + 1) points).
    double screen_fraction = 0.1;
    // Share of the budget kept for the final polish.
    double polish_fraction = 0.1;
    // CMA-ES runs raced side by side in a tournament (fewer when the budget is small).
    std::size_t runs = 8;
    // Population of the first CMA-ES run: max(min_population, 4 + floor(3 ln d)).
    std::size_t min_population = 8;
    // Each restart multiplies the population by this (IPOP).
    double population_growth = 2.0;
    // Initial step of a run, as a fraction of the (transformed) box.
    double initial_step = 0.25;
    // Initial step of the polish run.
    double polish_step = 0.02;
    // A gain is searched in log coordinates when its box is [lo, hi] with lo >= 0 and
    // hi >= log_span · lo (lo = 0 included).
    double log_span = 100.0;
    // A run ends when its best improved by less than this (relative) over its last
    // 10 + ceil(30 d / lambda) generations, or when its step falls under step_tolerance.
    double stagnation_rel = 1e-5;
    double step_tolerance = 1e-9;
    std::uint64_t default_max_evals = 3000;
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
