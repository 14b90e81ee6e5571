#pragma once
// The job queue of `tuner serve`: a bounded FIFO served by N workers that run run_tuning, the live
// state each job shows its event streams, the store's writes (and their retries when the store
// fails). The HTTP routes (routes.hpp) call it; it knows nothing of HTTP.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "apps/service/serve.hpp"
#include "apps/service/serve_store.hpp"
#include "apps/service/views.hpp"

namespace pendulum::serve {

// What a running (or queued) job shows its SSE listeners (its own stream and the multiplexed
// one, /v1/events).
struct LiveJob {
    std::mutex m;
    std::condition_variable cv;
    std::vector<opt::HistoryRow> rows;
    bool ended = false;
    std::string status = "queued";
    std::atomic<bool> cancel{false};       // stop at the next iteration
    std::atomic<bool> user_cancel{false};  // … because a user asked (else: the server stops)
};

class Service {
  public:
    Service(const ServeOptions& options, JobStore& store, std::string scenario_dir)
        : options_(options), store_(store), scenario_dir_(std::move(scenario_dir)) {}

    void start(const std::vector<std::int64_t>& queued);

    // Stops taking jobs, interrupts the running ones (best-so-far kept, status interrupted) and
    // waits for the workers. Queued jobs stay queued in the store for the next start.
    void shutdown();

    bool stopping() const;

    // 201 {id, status} or a RequestError (400 bad field, 429 queue full, 503 stopping).
    ojson submit(const ojson& body);

    // The job's status after the request: cancelled (queued), running (will stop at the next
    // iteration), or std::nullopt when it had ended already.
    std::optional<std::string> cancel(std::int64_t id);

    std::shared_ptr<LiveJob> live(std::int64_t id);

    std::size_t queued() const;
    int running() const { return running_.load(); }

    // A job's end that the store could not take yet (a full disk): what the API shows meanwhile.
    struct UnrecordedEnd {
        std::string status;
        std::optional<ojson> result;
        std::string error;
        double finished_at = 0;
    };
    std::map<std::int64_t, UnrecordedEnd> unrecorded() const;
    // The stored record, with its end if that is still waiting for the store: a job whose end
    // could not be written is shown ended (failed, with the store's error), never "running".
    void overlay(JobRecord& r) const;
    void overlay(JobSummary& r) const;

    // The live jobs (queued or running), by id.
    std::vector<std::pair<std::int64_t, std::shared_ptr<LiveJob>>> live_jobs() const;
    // Waits until something a live job shows has changed since `seen` (a row, a status, a job
    // added or ended), or `timeout`, or the server stops; returns the current version.
    std::uint64_t wait_change(std::uint64_t seen, std::chrono::milliseconds timeout);

  private:
    void bump(bool stopping = false);

    void end_live(const std::shared_ptr<LiveJob>& live, const std::string& status);

    // store_.finish, or, when the store fails (a full disk), the end kept in memory and shown by
    // the API (overlay) until the retry thread has written it.
    void record_end(std::int64_t id, const std::string& status, const std::optional<ojson>& result,
                    const std::string& error);

    // Writes the ends the store refused before; true when none is left.
    bool retry_unrecorded();

    void retry_loop();

    void worker_loop();

    void run_job(std::int64_t id, const std::shared_ptr<LiveJob>& live);

    const ServeOptions& options_;
    JobStore& store_;
    std::string scenario_dir_;
    mutable std::mutex m_;
    std::condition_variable cv_;
    std::deque<std::int64_t> queue_;
    std::map<std::int64_t, std::shared_ptr<LiveJob>> live_;
    bool stopping_ = false;
    std::vector<std::thread> workers_;
    std::atomic<int> running_{0};
    // ends waiting for the store (guarded by retry_m_), and the thread that retries them
    mutable std::mutex retry_m_;
    std::condition_variable retry_cv_;
    std::map<std::int64_t, UnrecordedEnd> unrecorded_;
    std::thread retry_thread_;
    bool retry_stop_ = false;  // guarded by retry_m_
    // the change counter the multiplexed event stream waits on
    std::mutex bus_m_;
    std::condition_variable bus_cv_;
    std::uint64_t bus_version_ = 0;
    bool bus_stopping_ = false;
};

}  // namespace pendulum::serve
