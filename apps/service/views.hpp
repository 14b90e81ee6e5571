#pragma once
// How the service shows a job: the JSON of a job, a list entry, a history row, an error body and
// a Server-Sent Event (docs: README, "The API").
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/service/serve_store.hpp"
#include "optimizers/optimizer.hpp"

namespace pendulum::serve {

using ojson = nlohmann::ordered_json;

double now_s();                           // seconds since the epoch
ojson iso_time(std::optional<double> t);  // null, or "2024-05-01T12:00:00.123Z"

// The gain names of a stored request's controller into `names`; the error text if it has none.
std::string gain_names_of(const ojson& request, std::vector<std::string>& names);
ojson row_json(const opt::HistoryRow& r);
ojson job_json(const JobRecord& r, bool with_result);
// A job list entry: job_json's shape without the result, and with the request's scenario as its
// name only ({"name": ..., "inline": true} for an inline one; GET /v1/jobs/ID has it whole).
ojson summary_json(const JobSummary& r);
// {"error": message, "field": field or null}
std::string error_body(const std::string& field, const std::string& message);
std::string sse_event(const char* event, const ojson& data,
                      std::optional<std::size_t> id = std::nullopt);

}  // namespace pendulum::serve
