#pragma once
// Convergence history export (docs/optimisation.md §7):
// iteration,evaluations,wall_time_s,best_cost,<names...>.
#include <string>

#include "optimizers/optimizer.hpp"

namespace opt {

std::string history_csv(const Result& result);
// {"algorithm":..., "columns":[...], "rows":[[...], ...]}
std::string history_json(const Result& result);
// CSV, or JSON when the path ends in ".json".
std::string history_for_path(const Result& result, const std::string& path);

}  // namespace opt
