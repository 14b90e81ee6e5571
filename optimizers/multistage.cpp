#include "optimizers/multistage.hpp"

#include <cmath>

namespace opt {

void TwoStage::run(Session& session) const {
    const std::uint64_t total = session.evaluations() + session.remaining();
    const auto first_cap =
        static_cast<std::uint64_t>(std::floor(first_share_ * static_cast<double>(total)));
    session.set_stage_cap(std::max<std::uint64_t>(1, first_cap));
    first_->run(session);
    session.set_stage_cap(std::nullopt);
    if (session.should_stop() || !session.has_best()) return;
    // The second stage starts from the first stage's best point, in the same session: one
    // budget, one best-so-far, one history.
    session.set_start_point(session.best_x());
    second_->run(session);
}

}  // namespace opt
