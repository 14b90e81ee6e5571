#pragma once
// The job store of `tuner serve`: one SQLite file (WAL) that holds every job, its request, status,
// progress, result and history. Each state change is one transaction and the history grows by one
// row per iteration, so a crash loses at most the iteration in flight. Thread-safe (one connection
// behind a mutex; every statement is short).
#include <cstdint>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "optimizers/optimizer.hpp"

struct sqlite3;

namespace pendulum::serve {

inline constexpr const char* kStatuses[] = {"queued", "running",   "done",
                                            "failed", "cancelled", "interrupted"};
bool is_status(const std::string& s);
bool is_terminal(const std::string& status);  // done, failed, cancelled, interrupted

struct JobRecord {
    std::int64_t id = 0;
    std::string status;
    nlohmann::ordered_json request;  // as accepted (validated), replayed on --resume
    std::string algorithm;           // the optimiser's full name
    double created_at = 0;           // Unix seconds
    std::optional<double> started_at, finished_at;
    std::uint64_t iteration = 0, evaluations = 0;
    std::optional<double> best_cost;
    std::vector<double> best_gains;
    std::optional<nlohmann::ordered_json> result;  // the object `tuner --json` prints
    std::string error;
    int attempts = 0;
};

// What the job list shows of a job: everything but the inline scenario and the result, which
// can be megabytes (a summary is read without them: SQLite's json_remove, not a parse here).
struct JobSummary {
    std::int64_t id = 0;
    std::string status;
    nlohmann::ordered_json request;            // the request without "scenario"
    std::optional<std::string> scenario_name;  // a shipped name, or an inline scenario's "name"
    bool inline_scenario = false;
    std::string algorithm;
    double created_at = 0;
    std::optional<double> started_at, finished_at;
    std::uint64_t iteration = 0, evaluations = 0;
    std::optional<double> best_cost;
    std::vector<double> best_gains;
    std::string error;
    int attempts = 0;
};

class JobStore {
  public:
    // Opens (creating if needed) the database; throws std::runtime_error naming the file.
    explicit JobStore(const std::string& path);
    ~JobStore();
    JobStore(const JobStore&) = delete;
    JobStore& operator=(const JobStore&) = delete;

    std::int64_t insert(const nlohmann::ordered_json& request, const std::string& algorithm,
                        double now);
    std::optional<JobRecord> get(std::int64_t id);
    // Newest first; status empty: all.
    std::vector<JobRecord> list(const std::string& status, std::size_t limit);
    // Summaries, newest first, of the jobs with an id below `before` (a page of the list: the
    // next page starts below the last id of this one); status empty: all.
    std::vector<JobSummary> summaries(const std::string& status, std::size_t limit,
                                      std::int64_t before);
    std::size_t count(const std::string& status);

    // queued → running: progress and history start afresh, attempts + 1.
    void mark_running(std::int64_t id, double now);
    // One transaction: the history row and the job's progress.
    void append_progress(std::int64_t id, const opt::HistoryRow& row);
    void finish(std::int64_t id, const std::string& status,
                const std::optional<nlohmann::ordered_json>& result, const std::string& error,
                double now);
    std::vector<opt::HistoryRow> history(std::int64_t id);

    // At start: jobs left running become interrupted (keeping their progress and history). With
    // `resume`, interrupted jobs go back to queued. Returns the queued jobs' ids, oldest first.
    std::vector<std::int64_t> recover(bool resume);

    std::string integrity_check();

  private:
    void exec(const char* sql);
    sqlite3* db_ = nullptr;
    std::mutex mutex_;
};

}  // namespace pendulum::serve
