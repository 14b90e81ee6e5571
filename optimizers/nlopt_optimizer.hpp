#pragma once
// NLopt's derivative-free methods behind the Optimizer interface.
#include "optimizers/optimizer.hpp"

namespace opt {

struct NloptOptions {
    std::string algorithm = "LN_BOBYQA";        // NLopt's own name, without the NLOPT_ prefix
    std::string local_algorithm = "LN_BOBYQA";  // for GN_MLSL / GN_MLSL_LDS
    double initial_step_fraction = 0.1;  // initial step = fraction·(ub − lb), per variable
    double xtol_rel = 1e-8;              // ends one local run; the next restart follows
    double ftol_rel = 1e-10;
    std::uint64_t default_max_evals = kPaperBudget;  // same as the paper's PSO budget
};

// Local methods (LN_*) restart from seeded random points until the budget is spent; the first
// start is RunOptions::x0 or the box centre. Global methods (GN_*) run once on the whole budget.
// nlopt::srand is called in the running thread before every run, with a seed derived from
// (seed, restart).
class NloptOptimizer final : public Optimizer {
  public:
    explicit NloptOptimizer(NloptOptions options);
    std::string name() const override;
    std::uint64_t default_max_evals(std::size_t) const override {
        return options_.default_max_evals;
    }
    void run(Session& session) const override;
    bool is_local() const { return local_; }

  private:
    NloptOptions options_;
    int algorithm_ = 0;
    int local_algorithm_ = 0;
    bool local_ = false;
    bool needs_local_ = false;
};

// Every derivative-free NLopt algorithm this build knows, with NLopt's own description.
std::vector<AlgorithmInfo> nlopt_algorithms();

}  // namespace opt
