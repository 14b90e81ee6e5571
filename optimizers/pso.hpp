#pragma once
// Generational particle swarm optimisation (paper eq. 34-35; docs/optimisation.md §4): the whole
// swarm is one batch, so the cost engine evaluates it in parallel.
#include "optimizers/optimizer.hpp"

namespace opt {

struct PsoOptions {
    std::string preset = "paper";
    std::size_t swarm = 30;                 // particles
    std::optional<std::size_t> iterations;  // default: max_evals / swarm (rounded up), else 100
    double w_start = 1.4;                   // inertia at the first velocity update
    double w_end = 1.4;                     // ... and at the last (linear in between)
    double c1 = 2.0;                        // personal acceleration
    double c2 = 2.0;                        // social acceleration
    double vmax_fraction = 0.2;             // |v_j| ≤ vmax_fraction·(ub_j − lb_j)
    std::size_t default_iterations = 100;

    // "paper": Table 1 (30, 100 iterations, C1 = C2 = 2, w = 1.4);
    // "clerc": constriction-equivalent w = 0.7298, C1 = C2 = 1.49618;
    // "linear": w from 0.9 to 0.4 over the iterations, C1 = C2 = 2.
    static PsoOptions preset_named(const std::string& preset);
};

class Pso final : public Optimizer {
  public:
    explicit Pso(PsoOptions options) : options_(std::move(options)) {}
    std::string name() const override { return "pso:" + options_.preset; }
    std::uint64_t default_max_evals(std::size_t) const override {
        return options_.swarm * options_.iterations.value_or(options_.default_iterations);
    }
    void run(Session& session) const override;
    const PsoOptions& options() const { return options_; }

  private:
    PsoOptions options_;
};

}  // namespace opt
