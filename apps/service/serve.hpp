#pragma once
// `tuner serve`: the tuning service. HTTP/1.1 + JSON (cpp-httplib), a SQLite job store, a bounded
// FIFO queue served by N workers that run the tuning library's run_tuning, live progress as
// Server-Sent Events, and the dashboard (apps/service/web/).
#include <atomic>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/tuning/tuning.hpp"

namespace pendulum::serve {

inline constexpr int kMaxWorkers = 256;

struct ServeOptions {
    std::string bind = "127.0.0.1";
    int port = 8080;  // 0: any free port (printed on stdout)
    std::string db = "tuner-jobs.db";
    int workers = 1;
    int queue_limit = 64;  // jobs waiting (not running) at most; more → 429
    std::string token_file;
    bool resume = false;
    int http_threads = 96;       // connections served at once (SSE clients hold one each)
    int job_nice = 10;           // the tuning threads' nice value (the API's threads keep 0)
    double max_job_work = 1e10;  // plant steps a job may take (variants × samples × evaluations)
    std::vector<std::string> allow_origins;  // extra origins allowed (http://host:port)
    double header_timeout_s = 5;             // a request's whole head must arrive within this
    int max_client_connections = 64;         // connections one client address may hold at once
};

// A request the service refuses: HTTP status, the field at fault ("" for the body as a whole)
// and a message in the CLI's words ("max_evals: must be at least 1, got 0").
struct RequestError {
    int status = 400;
    std::string field;
    std::string message;
};

// A request's keys are the job fields marked `service` (apps/common/job_fields.hpp):
//   controller, scenario (a shipped name or an inline scenario object, docs/scenarios.md), algo,
//   seed, max_evals, time_limit, target, swarm, iterations, bounds ({"c": [1, 10]}).
struct JobRequest {
    app::TuneRequest tune;
    nlohmann::ordered_json normalized;  // what is stored and replayed
    std::string algorithm;              // the optimiser's full name
};

// Validates a job body with the CLI's own rules (build_tune_request, apply_bounds_json,
// probe_algorithm); a fault names the field (RequestError::field, e.g. "max_evals", "bounds.c").
// `scenario_dir` holds the shipped scenarios; a name is looked up there and nowhere else. Throws
// RequestError. The body is read by the project's strict reader (core/json_reader: keys in the
// file's order, duplicates refused), so an inline scenario is the scenario a file with the same
// text is.
JobRequest parse_job_request(const nlohmann::ordered_json& body, const std::string& scenario_dir);

// A job body nests a scenario a few levels deep: far less than files may (kMaxJsonDepth).
inline constexpr std::size_t kMaxRequestNesting = 64;

// The evaluations a job may make: its budget, or the algorithm's default.
std::uint64_t job_evaluations(const JobRequest& job);

// A job's work in plant steps: plant variants × samples × evaluations (the budget, or the
// algorithm's default). The server refuses a job above ServeOptions::max_job_work.
double job_work(const JobRequest& job);

// Names of the shipped scenarios (data/scenarios/*.json), sorted.
std::vector<std::string> shipped_scenarios(const std::string& scenario_dir);

// Runs the service until SIGINT/SIGTERM (or *stop becomes true). Prints
// "tuner serve: listening on http://HOST:PORT" on stdout once it accepts connections.
// Returns the exit code.
int run_serve(const ServeOptions& options, std::atomic<bool>* stop = nullptr);

}  // namespace pendulum::serve
