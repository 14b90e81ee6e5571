#include "optimizers/history.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

namespace opt {

namespace {
std::vector<std::string> column_names(const Result& r) {
    std::vector<std::string> cols = {"iteration", "evaluations", "wall_time_s", "best_cost"};
    const std::size_t dim = std::max(r.best_x.size(), r.names.size());
    for (std::size_t i = 0; i < dim; ++i)
        cols.push_back(i < r.names.size() ? r.names[i] : fmt::format("x{}", i + 1));
    return cols;
}
}  // namespace

std::string history_csv(const Result& r) {
    std::string out = fmt::format("{}\n", fmt::join(column_names(r), ","));
    for (const auto& row : r.history) {
        out += fmt::format("{},{},{:.6f},{:.17g}", row.iteration, row.evaluations, row.wall_time_s,
                           row.best_cost);
        for (double x : row.best_x) out += fmt::format(",{:.17g}", x);
        out += '\n';
    }
    return out;
}

std::string history_json(const Result& r) {
    nlohmann::ordered_json j;
    j["algorithm"] = r.algorithm;
    j["columns"] = column_names(r);
    auto rows = nlohmann::ordered_json::array();
    for (const auto& row : r.history) {
        auto a = nlohmann::ordered_json::array(
            {row.iteration, row.evaluations, row.wall_time_s, row.best_cost});
        for (double x : row.best_x) a.push_back(x);
        rows.push_back(std::move(a));
    }
    j["rows"] = std::move(rows);
    return j.dump(1) + "\n";
}

std::string history_for_path(const Result& r, const std::string& path) {
    const bool json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
    return json ? history_json(r) : history_csv(r);
}

}  // namespace opt
