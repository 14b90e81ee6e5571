#include "apps/service/service.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>

#include "core/controller.hpp"

namespace pendulum::serve {

void Service::start(const std::vector<std::int64_t>& queued) {
    {
        std::lock_guard lk(m_);
        for (auto id : queued) {
            live_[id] = std::make_shared<LiveJob>();
            queue_.push_back(id);
        }
    }
    for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { worker_loop(); });
    retry_thread_ = std::thread([this] { retry_loop(); });
}

void Service::shutdown() {
    {
        std::lock_guard lk(m_);
        stopping_ = true;
        queue_.clear();
        for (auto& [id, live] : live_) live->cancel = true;
    }
    cv_.notify_all();
    bump(/*stopping=*/true);  // the event streams end
    for (auto& t : workers_) t.join();
    workers_.clear();
    {
        std::lock_guard lk(retry_m_);
        retry_stop_ = true;
    }
    retry_cv_.notify_all();
    if (retry_thread_.joinable()) retry_thread_.join();
    retry_unrecorded();  // a last try; what still fails is found "interrupted" at the next
                         // start
    for (const auto& [id, end] : unrecorded()) {
        spdlog::error(
            "job {}: its end ({}{}{}) could not be recorded in the job store; the next start "
            "finds it interrupted",
            id, end.status, end.error.empty() ? "" : ": ", end.error);
    }
    {
        std::lock_guard lk(m_);
        for (auto& [id, live] : live_) {
            std::lock_guard l2(live->m);
            live->ended = true;
            live->cv.notify_all();
        }
    }
    bump();
}

bool Service::stopping() const {
    std::lock_guard lk(m_);
    return stopping_;
}

ojson Service::submit(const ojson& body) {
    JobRequest jr = parse_job_request(body, scenario_dir_);
    if (const double work = job_work(jr); work > options_.max_job_work)
        throw RequestError{
            400, "max_evals",
            fmt::format("max_evals: the job's work, {} plant variant(s) x {} samples x {} "
                        "evaluations = {:.3g} plant steps, exceeds this server's limit "
                        "(--max-job-work {:.3g}); lower max_evals or the scenario's size",
                        std::max<std::size_t>(1, jr.tune.scenario.plant_variants.size()),
                        jr.tune.scenario.steps, job_evaluations(jr), work, options_.max_job_work)};
    std::lock_guard lk(m_);
    if (stopping_) throw RequestError{503, "", "the server is stopping"};
    if (queue_.size() >= static_cast<std::size_t>(options_.queue_limit))
        throw RequestError{
            429, "", fmt::format("queue full ({} jobs waiting); try again later", queue_.size())};
    std::int64_t id = 0;
    try {
        id = store_.insert(jr.normalized, jr.algorithm, now_s());
    } catch (const std::exception& e) {
        throw RequestError{503, "",
                           fmt::format("the job store cannot take the job ({}); try again "
                                       "later",
                                       e.what())};
    }
    live_[id] = std::make_shared<LiveJob>();
    queue_.push_back(id);
    cv_.notify_one();
    bump();
    return ojson{{"id", id}, {"status", "queued"}};
}

std::optional<std::string> Service::cancel(std::int64_t id) {
    std::unique_lock lk(m_);
    auto it = std::find(queue_.begin(), queue_.end(), id);
    if (it != queue_.end()) {
        queue_.erase(it);
        auto live = live_[id];
        live_.erase(id);
        record_end(id, "cancelled", std::nullopt, "cancelled before it started");
        lk.unlock();
        end_live(live, "cancelled");
        return "cancelled";
    }
    auto l = live_.find(id);
    if (l == live_.end()) return std::nullopt;
    l->second->user_cancel = true;
    l->second->cancel = true;
    return "running";
}

std::shared_ptr<LiveJob> Service::live(std::int64_t id) {
    std::lock_guard lk(m_);
    auto it = live_.find(id);
    return it == live_.end() ? nullptr : it->second;
}

std::size_t Service::queued() const {
    std::lock_guard lk(m_);
    return queue_.size();
}

std::map<std::int64_t, Service::UnrecordedEnd> Service::unrecorded() const {
    std::lock_guard lk(retry_m_);
    return unrecorded_;
}

void Service::overlay(JobRecord& r) const {
    std::lock_guard lk(retry_m_);
    const auto it = unrecorded_.find(r.id);
    if (it == unrecorded_.end()) return;
    r.status = it->second.status;
    r.error = it->second.error;
    r.result = it->second.result;
    r.finished_at = it->second.finished_at;
}

void Service::overlay(JobSummary& r) const {
    std::lock_guard lk(retry_m_);
    const auto it = unrecorded_.find(r.id);
    if (it == unrecorded_.end()) return;
    r.status = it->second.status;
    r.error = it->second.error;
    r.finished_at = it->second.finished_at;
}

std::vector<std::pair<std::int64_t, std::shared_ptr<LiveJob>>> Service::live_jobs() const {
    std::lock_guard lk(m_);
    return {live_.begin(), live_.end()};
}

std::uint64_t Service::wait_change(std::uint64_t seen, std::chrono::milliseconds timeout) {
    std::unique_lock lk(bus_m_);
    bus_cv_.wait_for(lk, timeout, [&] { return bus_version_ != seen || bus_stopping_; });
    return bus_version_;
}

void Service::bump(bool stopping) {
    {
        std::lock_guard lk(bus_m_);
        ++bus_version_;
        bus_stopping_ = bus_stopping_ || stopping;
    }
    bus_cv_.notify_all();
}

void Service::end_live(const std::shared_ptr<LiveJob>& live, const std::string& status) {
    if (!live) return;
    {
        std::lock_guard l(live->m);
        live->status = status;
        live->ended = true;
        live->cv.notify_all();
    }
    bump();
}

bool Service::retry_unrecorded() {
    for (const auto& [id, end] : unrecorded()) {
        try {
            store_.finish(id, end.status, end.result, end.error, end.finished_at);
        } catch (const std::exception&) {
            continue;  // still failing: the next round
        }
        spdlog::info("job {}: its end ({}) is now recorded", id, end.status);
        std::lock_guard lk(retry_m_);
        unrecorded_.erase(id);
    }
    std::lock_guard lk(retry_m_);
    return unrecorded_.empty();
}

void Service::retry_loop() {
    std::unique_lock lk(retry_m_);
    for (;;) {
        retry_cv_.wait_for(lk, std::chrono::seconds(1));
        if (retry_stop_) return;
        if (unrecorded_.empty()) continue;
        lk.unlock();
        retry_unrecorded();
        lk.lock();
    }
}

void Service::worker_loop() {
    // Tuning runs below the HTTP threads' priority, so that the API stays responsive while the
    // jobs keep every core busy. Linux: a thread's nice value is its own, and the TBB workers
    // that the first job's arena starts from here inherit it (the HTTP threads run no TBB
    // work).
    if (options_.job_nice > 0)
        ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), options_.job_nice);
    for (;;) {
        std::int64_t id = 0;
        std::shared_ptr<LiveJob> live;
        {
            std::unique_lock lk(m_);
            cv_.wait(lk, [&] { return stopping_ || !queue_.empty(); });
            if (stopping_) return;
            id = queue_.front();
            queue_.pop_front();
            live = live_[id];
            ++running_;
        }
        run_job(id, live);
        --running_;
        bump();
    }
}

void Service::run_job(std::int64_t id, const std::shared_ptr<LiveJob>& live) {
    std::string status = "failed", error;
    std::optional<ojson> result;
    std::string store_error;  // the first failed progress write: the job stops and fails
    try {
        try {
            store_.mark_running(id, now_s());
        } catch (const std::exception& e) {
            throw std::runtime_error(fmt::format("the job could not start: {}", e.what()));
        }
        {
            std::lock_guard l(live->m);
            live->status = "running";
            live->cv.notify_all();
        }
        bump();
        const auto rec = store_.get(id);
        if (!rec) throw std::runtime_error("job vanished from the store");
        const JobRequest jr = parse_job_request(rec->request, scenario_dir_);
        spdlog::info("job {}: {} on {} with {}", id, rec->request.value("controller", ""),
                     jr.tune.scenario.name, jr.algorithm);
        const app::TuneOutcome out = app::run_tuning(
            jr.tune,
            [&](const opt::HistoryRow& row) {
                if (store_error.empty()) {
                    try {
                        store_.append_progress(id, row);
                    } catch (const std::exception& e) {
                        // A history the store does not have is no result to keep running
                        // for: stop here (best-so-far kept) and fail with the store's error.
                        store_error = e.what();
                        live->cancel = true;
                    }
                }
                {
                    std::lock_guard l(live->m);
                    live->rows.push_back(row);
                    live->cv.notify_all();
                }
                bump();
            },
            &live->cancel, /*with_sensitivity=*/true);
        result = app::tune_result_json(jr.tune, out, std::nullopt);
        const bool stopped = out.result.stop_reason == opt::StopReason::interrupted;
        if (!store_error.empty())
            error = fmt::format("the job's progress could not be recorded ({}); it was stopped",
                                store_error);
        else if (stopped && live->user_cancel)
            status = "cancelled";
        else if (stopped && live->cancel)
            status = "interrupted", error = "the server stopped while the job ran";
        else if (out.result.evaluations == 0)
            error = "no evaluation was made (is time_limit too short?)";
        else
            status = "done";
    } catch (const RequestError& e) {
        error = e.message;
    } catch (const std::exception& e) {
        error = e.what();
    }
    {
        // One step for a cancel (which looks in live_ under m_): the job is live, or it has
        // ended and its end is in the store or in the overlay, never in between.
        std::lock_guard lk(m_);
        record_end(id, status, result, error);
        live_.erase(id);
    }
    spdlog::info("job {}: {}{}{}", id, status, error.empty() ? "" : ": ", error);
    end_live(live, status);
}

void Service::record_end(std::int64_t id, const std::string& status,
                         const std::optional<ojson>& result, const std::string& error) {
    const double t = now_s();
    try {
        store_.finish(id, status, result, error, t);
        return;
    } catch (const std::exception& e) {
        spdlog::warn("job {}: cannot record its end ({}) yet: {}; retrying every second", id,
                     status, e.what());
    }
    {
        std::lock_guard lk(retry_m_);
        unrecorded_[id] = UnrecordedEnd{status, result, error, t};
    }
    retry_cv_.notify_all();
}

}  // namespace pendulum::serve
