#include "apps/service/views.hpp"

#include <fmt/format.h>

#include <chrono>
#include <ctime>

#include "apps/common/app_common.hpp"
#include "core/controller.hpp"

namespace pendulum::serve {

double now_s() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

ojson iso_time(std::optional<double> t) {
    if (!t) return nullptr;
    const auto secs = static_cast<std::time_t>(*t);
    const int ms = static_cast<int>((*t - static_cast<double>(secs)) * 1000);
    std::tm tm{};
    gmtime_r(&secs, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
    return fmt::format("{}.{:03d}Z", buf, ms);
}

std::string gain_names_of(const ojson& request, std::vector<std::string>& names) {
    try {
        const auto kind =
            app::parse_controller_flag("--controller", request.value("controller", std::string()));
        names.clear();
        for (const auto& n : controller_info(kind).gain_names) names.emplace_back(n);
    } catch (const std::exception& e) {
        return e.what();
    }
    return {};
}

ojson row_json(const opt::HistoryRow& r) {
    ojson j;
    j["iteration"] = r.iteration;
    j["evaluations"] = r.evaluations;
    j["wall_time_s"] = r.wall_time_s;
    j["best_cost"] = r.best_cost;
    j["best_gains"] = r.best_x;
    return j;
}

ojson job_json(const JobRecord& r, bool with_result) {
    std::vector<std::string> names;
    gain_names_of(r.request, names);
    ojson j;
    j["id"] = r.id;
    j["status"] = r.status;
    j["created_at"] = iso_time(r.created_at);
    j["started_at"] = iso_time(r.started_at);
    j["finished_at"] = iso_time(r.finished_at);
    j["attempts"] = r.attempts;
    j["algorithm"] = r.algorithm;
    j["request"] = r.request;
    ojson p;
    p["iteration"] = r.iteration;
    p["evaluations"] = r.evaluations;
    p["max_evals"] = r.request.contains("max_evals") ? r.request["max_evals"] : ojson(nullptr);
    p["best_cost"] = r.best_cost ? ojson(*r.best_cost) : ojson(nullptr);
    p["best_gains"] = r.best_gains;
    p["gain_names"] = names;
    j["progress"] = std::move(p);
    if (with_result) j["result"] = r.result ? *r.result : ojson(nullptr);
    j["error"] = r.error.empty() ? ojson(nullptr) : ojson(r.error);
    return j;
}

ojson summary_json(const JobSummary& r) {
    std::vector<std::string> names;
    gain_names_of(r.request, names);
    ojson request = r.request;
    if (r.inline_scenario)
        request["scenario"] = ojson{
            {"name", r.scenario_name ? ojson(*r.scenario_name) : ojson(nullptr)}, {"inline", true}};
    else
        request["scenario"] = r.scenario_name ? ojson(*r.scenario_name) : ojson(nullptr);
    ojson j;
    j["id"] = r.id;
    j["status"] = r.status;
    j["created_at"] = iso_time(r.created_at);
    j["started_at"] = iso_time(r.started_at);
    j["finished_at"] = iso_time(r.finished_at);
    j["attempts"] = r.attempts;
    j["algorithm"] = r.algorithm;
    j["request"] = std::move(request);
    ojson p;
    p["iteration"] = r.iteration;
    p["evaluations"] = r.evaluations;
    p["max_evals"] = r.request.contains("max_evals") ? r.request["max_evals"] : ojson(nullptr);
    p["best_cost"] = r.best_cost ? ojson(*r.best_cost) : ojson(nullptr);
    p["best_gains"] = r.best_gains;
    p["gain_names"] = names;
    j["progress"] = std::move(p);
    j["error"] = r.error.empty() ? ojson(nullptr) : ojson(r.error);
    return j;
}

std::string error_body(const std::string& field, const std::string& message) {
    ojson j;
    j["error"] = message;
    j["field"] = field.empty() ? ojson(nullptr) : ojson(field);
    return j.dump();
}

std::string sse_event(const char* event, const ojson& data, std::optional<std::size_t> id) {
    std::string s = fmt::format("event: {}\n", event);
    if (id) s += fmt::format("id: {}\n", *id);
    return s + "data: " + data.dump() + "\n\n";
}

}  // namespace pendulum::serve
