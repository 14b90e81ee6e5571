#pragma once
// Two stages, "A>B": A explores with a share of the budget, B polishes from A's best point.
#include "optimizers/optimizer.hpp"

namespace opt {

class TwoStage final : public Optimizer {
  public:
    // first_share: fraction of the evaluation budget the first stage may spend (default 0.8).
    TwoStage(std::unique_ptr<Optimizer> first, std::unique_ptr<Optimizer> second,
             double first_share = 0.8)
        : first_(std::move(first)), second_(std::move(second)), first_share_(first_share) {}
    std::string name() const override { return first_->name() + ">" + second_->name(); }
    std::uint64_t default_max_evals(std::size_t dim) const override {
        return first_->default_max_evals(dim);
    }
    void run(Session& session) const override;

  private:
    std::unique_ptr<Optimizer> first_, second_;
    double first_share_;
};

}  // namespace opt
