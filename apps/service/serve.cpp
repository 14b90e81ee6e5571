#include "apps/service/serve.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <httplib.h>
#include <netinet/in.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "apps/common/app_common.hpp"
#include "apps/common/job_fields.hpp"
#include "apps/service/http_gate.hpp"
#include "apps/service/serve_store.hpp"
#include "core/errors.hpp"
#include "core/json_reader.hpp"
#include "core/version.hpp"
#include "optimizers/history.hpp"

namespace pendulum::serve {

namespace {

using ojson = nlohmann::ordered_json;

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

// A job body nests a scenario a few levels deep: far less than files may (kMaxJsonDepth).
constexpr std::size_t kMaxNesting = 64;

// The keys a request may have: the job fields marked service (apps/common/job_fields.hpp).
const std::vector<std::string>& request_keys() {
    static const std::vector<std::string> keys = [] {
        std::vector<std::string> k;
        for (const auto& f : app::kJobFields)
            if (f.service) k.emplace_back(f.name);
        return k;
    }();
    return keys;
}

}  // namespace

std::vector<std::string> shipped_scenarios(const std::string& scenario_dir) {
    std::vector<std::string> names;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(scenario_dir, ec))
        if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
    std::sort(names.begin(), names.end());
    return names;
}

JobRequest parse_job_request(const ojson& body, const std::string& scenario_dir) {
    if (!body.is_object()) throw RequestError{400, "", "body: must be a JSON object"};
    const auto& keys = request_keys();
    for (const auto& [key, value] : body.items()) {
        if (std::find(keys.begin(), keys.end(), key) == keys.end())
            throw RequestError{
                400, key, fmt::format("{}: unknown field (known: {})", key, fmt::join(keys, ", "))};
    }
    auto present = [&](const char* key) { return body.contains(key) && !body.at(key).is_null(); };
    auto get_string = [&](const char* key) -> std::optional<std::string> {
        if (!present(key)) return std::nullopt;
        if (!body.at(key).is_string())
            throw RequestError{400, key, fmt::format("{}: must be a string", key)};
        return body.at(key).get<std::string>();
    };
    auto get_int = [&](const char* key) -> std::optional<std::int64_t> {
        if (!present(key)) return std::nullopt;
        const auto& v = body.at(key);
        if (v.is_number_unsigned() &&
            v.get<std::uint64_t>() >
                static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
            throw RequestError{400, key, fmt::format("{}: out of range", key)};
        if (!v.is_number_integer())
            throw RequestError{400, key, fmt::format("{}: must be an integer", key)};
        return v.get<std::int64_t>();
    };
    auto get_number = [&](const char* key) -> std::optional<double> {
        if (!present(key)) return std::nullopt;
        if (!body.at(key).is_number())
            throw RequestError{400, key, fmt::format("{}: must be a number", key)};
        return body.at(key).get<double>();
    };

    app::TuneFields flags;
    ojson normalized;
    flags.controller = get_string("controller").value_or("");
    normalized["controller"] = flags.controller;

    if (present("scenario") && body.at("scenario").is_object()) {
        try {
            flags.scenario = parse_scenario(body.at("scenario").dump(), "scenario");
        } catch (const InputError& e) {
            throw RequestError{400, "scenario", e.what()};
        }
        flags.scenario_path = "inline";
        normalized["scenario"] = body.at("scenario");
    } else {
        if (present("scenario") && !body.at("scenario").is_string())
            throw RequestError{
                400, "scenario",
                "scenario: must be a shipped scenario's name or an inline scenario object"};
        const std::string name = get_string("scenario").value_or("paper-nominal");
        const auto names = shipped_scenarios(scenario_dir);
        if (std::find(names.begin(), names.end(), name) == names.end())
            throw RequestError{400, "scenario",
                               fmt::format("scenario: '{}' is not a shipped scenario ({}); give a "
                                           "name or an inline object",
                                           name, fmt::join(names, ", "))};
        flags.scenario_path = (std::filesystem::path(scenario_dir) / (name + ".json")).string();
        normalized["scenario"] = name;
    }
    flags.algo = get_string("algo").value_or("pso");
    normalized["algo"] = flags.algo;
    flags.seed = get_int("seed").value_or(1);
    normalized["seed"] = flags.seed;
    flags.max_evals = get_int("max_evals");
    flags.time_limit = get_number("time_limit");
    flags.target = get_number("target");
    flags.swarm = get_int("swarm");
    flags.iterations = get_int("iterations");
    if (flags.max_evals) normalized["max_evals"] = *flags.max_evals;
    if (flags.time_limit) normalized["time_limit"] = *flags.time_limit;
    if (flags.target) normalized["target"] = *flags.target;
    if (flags.swarm) normalized["swarm"] = *flags.swarm;
    if (flags.iterations) normalized["iterations"] = *flags.iterations;
    if (present("bounds")) normalized["bounds"] = body.at("bounds");

    JobRequest out;
    try {
        out.tune = app::build_tune_request(flags);
        // The JSON form of a box, {"c": [1, 10]}; a fault names its entry ("bounds.c").
        app::apply_bounds_json(present("bounds") ? body.at("bounds") : ojson::object(), "",
                               "bounds", out.tune.controller, out.tune.lower, out.tune.upper);
        out.algorithm = app::probe_algorithm(out.tune)->name();
    } catch (const app::FieldError& e) {
        throw RequestError{400, e.field(), e.what()};
    } catch (const InputError& e) {
        throw RequestError{400, e.field(), e.what()};
    }
    out.normalized = std::move(normalized);
    return out;
}

namespace {
std::uint64_t job_evaluations(const JobRequest& job) {
    if (job.tune.budget.max_evals) return *job.tune.budget.max_evals;
    return app::probe_algorithm(job.tune)->default_max_evals(
        controller_info(job.tune.controller).dimension());
}
}  // namespace

double job_work(const JobRequest& job) {
    const double variants =
        static_cast<double>(std::max<std::size_t>(1, job.tune.scenario.plant_variants.size()));
    return variants * static_cast<double>(job.tune.scenario.steps) *
           static_cast<double>(job_evaluations(job));
}

namespace {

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

// A job list entry: job_json's shape without the result, and with the request's scenario as its
// name only ({"name": ..., "inline": true} for an inline one; GET /v1/jobs/ID has it whole).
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

class Service {
  public:
    Service(const ServeOptions& options, JobStore& store, std::string scenario_dir)
        : options_(options), store_(store), scenario_dir_(std::move(scenario_dir)) {}

    void start(const std::vector<std::int64_t>& queued) {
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

    // Stops taking jobs, interrupts the running ones (best-so-far kept, status interrupted) and
    // waits for the workers. Queued jobs stay queued in the store for the next start.
    void shutdown() {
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

    bool stopping() const {
        std::lock_guard lk(m_);
        return stopping_;
    }

    // 201 {id, status} or a RequestError (400 bad field, 429 queue full, 503 stopping).
    ojson submit(const ojson& body) {
        JobRequest jr = parse_job_request(body, scenario_dir_);
        if (const double work = job_work(jr); work > options_.max_job_work)
            throw RequestError{
                400, "max_evals",
                fmt::format("max_evals: the job's work, {} plant variant(s) x {} samples x {} "
                            "evaluations = {:.3g} plant steps, exceeds this server's limit "
                            "(--max-job-work {:.3g}); lower max_evals or the scenario's size",
                            std::max<std::size_t>(1, jr.tune.scenario.plant_variants.size()),
                            jr.tune.scenario.steps, job_evaluations(jr), work,
                            options_.max_job_work)};
        std::lock_guard lk(m_);
        if (stopping_) throw RequestError{503, "", "the server is stopping"};
        if (queue_.size() >= static_cast<std::size_t>(options_.queue_limit))
            throw RequestError{
                429, "",
                fmt::format("queue full ({} jobs waiting); try again later", queue_.size())};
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

    // The job's status after the request: cancelled (queued), running (will stop at the next
    // iteration), or std::nullopt when it had ended already.
    std::optional<std::string> cancel(std::int64_t id) {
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

    std::shared_ptr<LiveJob> live(std::int64_t id) {
        std::lock_guard lk(m_);
        auto it = live_.find(id);
        return it == live_.end() ? nullptr : it->second;
    }

    std::size_t queued() const {
        std::lock_guard lk(m_);
        return queue_.size();
    }
    int running() const { return running_.load(); }

    // A job's end that the store could not take yet (a full disk): what the API shows meanwhile.
    struct UnrecordedEnd {
        std::string status;
        std::optional<ojson> result;
        std::string error;
        double finished_at = 0;
    };
    std::map<std::int64_t, UnrecordedEnd> unrecorded() const {
        std::lock_guard lk(retry_m_);
        return unrecorded_;
    }
    // The stored record, with its end if that is still waiting for the store: a job whose end
    // could not be written is shown ended (failed, with the store's error), never "running".
    void overlay(JobRecord& r) const {
        std::lock_guard lk(retry_m_);
        const auto it = unrecorded_.find(r.id);
        if (it == unrecorded_.end()) return;
        r.status = it->second.status;
        r.error = it->second.error;
        r.result = it->second.result;
        r.finished_at = it->second.finished_at;
    }
    void overlay(JobSummary& r) const {
        std::lock_guard lk(retry_m_);
        const auto it = unrecorded_.find(r.id);
        if (it == unrecorded_.end()) return;
        r.status = it->second.status;
        r.error = it->second.error;
        r.finished_at = it->second.finished_at;
    }

    // The live jobs (queued or running), by id.
    std::vector<std::pair<std::int64_t, std::shared_ptr<LiveJob>>> live_jobs() const {
        std::lock_guard lk(m_);
        return {live_.begin(), live_.end()};
    }
    // Waits until something a live job shows has changed since `seen` (a row, a status, a job
    // added or ended), or `timeout`, or the server stops; returns the current version.
    std::uint64_t wait_change(std::uint64_t seen, std::chrono::milliseconds timeout) {
        std::unique_lock lk(bus_m_);
        bus_cv_.wait_for(lk, timeout, [&] { return bus_version_ != seen || bus_stopping_; });
        return bus_version_;
    }

  private:
    void bump(bool stopping = false) {
        {
            std::lock_guard lk(bus_m_);
            ++bus_version_;
            bus_stopping_ = bus_stopping_ || stopping;
        }
        bus_cv_.notify_all();
    }

    void end_live(const std::shared_ptr<LiveJob>& live, const std::string& status) {
        if (!live) return;
        {
            std::lock_guard l(live->m);
            live->status = status;
            live->ended = true;
            live->cv.notify_all();
        }
        bump();
    }

    // store_.finish, or, when the store fails (a full disk), the end kept in memory and shown by
    // the API (overlay) until the retry thread has written it.
    void record_end(std::int64_t id, const std::string& status, const std::optional<ojson>& result,
                    const std::string& error) {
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

    // Writes the ends the store refused before; true when none is left.
    bool retry_unrecorded() {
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

    void retry_loop() {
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

    void worker_loop() {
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

    void run_job(std::int64_t id, const std::shared_ptr<LiveJob>& live) {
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

std::string sse_event(const char* event, const ojson& data,
                      std::optional<std::size_t> id = std::nullopt) {
    std::string s = fmt::format("event: {}\n", event);
    if (id) s += fmt::format("id: {}\n", *id);
    return s + "data: " + data.dump() + "\n\n";
}

std::string read_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return {};
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

struct Asset {
    std::string content, type;
};

std::map<std::string, Asset> load_assets() {
    const std::string web = app::shipped_dir(app::Shipped::web);
    const std::vector<std::tuple<std::string, std::string, std::string>> files = {
        {"/", "index.html", "text/html; charset=utf-8"},
        {"/assets/app.js", "app.js", "text/javascript; charset=utf-8"},
        {"/assets/app.css", "app.css", "text/css; charset=utf-8"},
        {"/assets/uPlot.iife.min.js", "node_modules/uplot/dist/uPlot.iife.min.js",
         "text/javascript; charset=utf-8"},
        {"/assets/uPlot.min.css", "node_modules/uplot/dist/uPlot.min.css",
         "text/css; charset=utf-8"},
    };
    std::map<std::string, Asset> assets;
    for (const auto& [route, file, type] : files) {
        std::string text = read_text(web + "/" + file);
        if (text.empty()) {
            spdlog::warn("dashboard asset {}/{} is missing (run scripts/setup.sh)", web, file);
            continue;
        }
        assets[route] = {std::move(text), type};
    }
    return assets;
}

std::atomic<bool> g_stop_signal{false};
// The first SIGINT/SIGTERM stops the server cleanly; a second one ends the process at once
// (the job store is transactional: a job then running is found "interrupted" at the next start).
extern "C" void on_stop_signal(int sig) {
    if (g_stop_signal.exchange(true)) ::_exit(128 + sig);  // one exchange: two at once, one ends
}

std::optional<std::int64_t> parse_id(const std::string& text) {
    std::int64_t v = 0;
    for (char c : text) {
        if (c < '0' || c > '9') return std::nullopt;
        if (v > (std::numeric_limits<std::int64_t>::max() - 9) / 10) return std::nullopt;
        v = v * 10 + (c - '0');
    }
    return v;
}

// The whole header value against "Bearer TOKEN", in time that depends on the lengths only (never
// on where the first difference is): a NUL or anything else after the token is a different
// value.
bool same_secret(const std::string& given, const std::string& expected) {
    const std::size_t n = std::max(given.size(), expected.size());
    unsigned diff = given.size() == expected.size() ? 0u : 1u;
    for (std::size_t i = 0; i < n; ++i) {
        const unsigned char a = i < given.size() ? static_cast<unsigned char>(given[i]) : 0;
        const unsigned char b = i < expected.size() ? static_cast<unsigned char>(expected[i]) : 0;
        diff |= static_cast<unsigned>(a ^ b);
    }
    return diff == 0 && !expected.empty();
}

// Every value of a header, whole (cpp-httplib's get_header_value stops at a NUL).
std::vector<std::string> header_values(const httplib::Request& req, const char* name) {
    std::vector<std::string> out;
    const auto range = req.headers.equal_range(name);
    for (auto it = range.first; it != range.second; ++it) out.push_back(it->second);
    return out;
}

// cpp-httplib 0.11 listens with a backlog of 5: a burst of more new connections than that waits
// for SYN retransmits (1 s and more). Calling listen() again on the listening socket widens it.
void widen_listen_backlog(int port) {
    for (int fd = 0; fd < 1024; ++fd) {
        int listening = 0;
        socklen_t len = sizeof listening;
        if (::getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &len) != 0 || !listening)
            continue;
        sockaddr_storage addr{};
        socklen_t alen = sizeof addr;
        if (::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &alen) != 0) continue;
        int p = -1;
        if (addr.ss_family == AF_INET) p = ntohs(reinterpret_cast<sockaddr_in*>(&addr)->sin_port);
        if (addr.ss_family == AF_INET6)
            p = ntohs(reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port);
        if (p == port) ::listen(fd, SOMAXCONN);
    }
}

}  // namespace

int run_serve(const ServeOptions& options, std::atomic<bool>* stop) {
    if (options.workers < 1 || options.workers > kMaxWorkers)
        throw app::UsageError("--workers",
                              fmt::format("must be 1 to {}, got {}", kMaxWorkers, options.workers));
    if (!(options.max_job_work > 0)) throw app::UsageError("--max-job-work", "must be > 0");
    for (const auto& o : options.allow_origins)
        if (o.rfind("http://", 0) != 0 && o.rfind("https://", 0) != 0)
            throw app::UsageError("--allow-origin",
                                  fmt::format("'{}' is not an origin (http://HOST[:PORT])", o));
    if (!(options.header_timeout_s > 0 && options.header_timeout_s <= 3600))
        throw app::UsageError("--header-timeout", "must be > 0 and at most 3600 seconds");
    if (options.max_client_connections < 1)
        throw app::UsageError("--max-client-connections", "must be at least 1");
    if (options.queue_limit < 1)
        throw app::UsageError("--queue-limit",
                              fmt::format("must be at least 1, got {}", options.queue_limit));
    if (options.port < 0 || options.port > 65535)
        throw app::UsageError("--port", fmt::format("must be 0..65535, got {}", options.port));
    if (options.db.empty()) throw app::UsageError("--db", "empty path");
    const std::string token = options.token_file.empty()
                                  ? std::string()
                                  : app::read_token_file("--token-file", options.token_file);
    const bool loopback =
        options.bind == "127.0.0.1" || options.bind == "localhost" || options.bind == "::1";
    if (!loopback && token.empty())
        spdlog::warn(
            "serving on {} without --token-file: anyone who reaches this address can submit jobs",
            options.bind);

    // One server per job store: two would run the same queued job twice and interleave its
    // history. The lock (flock on the database file) goes with the process, a crash included.
    const int lock_fd = ::open(options.db.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd < 0)
        throw std::runtime_error(
            fmt::format("--db: {}: cannot open: {}", options.db, std::strerror(errno)));
    if (::flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
        const int err = errno;
        ::close(lock_fd);
        throw std::runtime_error(
            err == EWOULDBLOCK
                ? fmt::format("--db: {}: another tuner serve is using this job store", options.db)
                : fmt::format("--db: {}: cannot lock: {}", options.db, std::strerror(err)));
    }
    struct LockGuard {
        int fd;
        ~LockGuard() { ::close(fd); }
    } lock_guard{lock_fd};

    JobStore store(options.db);
    const std::vector<std::int64_t> queued = store.recover(options.resume);
    const std::string scenario_dir = app::shipped_dir(app::Shipped::scenarios);
    Service service(options, store, scenario_dir);
    const auto assets = load_assets();
    const double started = now_s();
    std::atomic<int> sse_clients{0};
    const int max_sse = std::max(1, options.http_threads - 16);

    GateLimits limits;
    limits.threads = options.http_threads;
    limits.head_timeout_s = options.header_timeout_s;
    limits.max_per_client = options.max_client_connections;
    GatedServer svr(limits);
    // Only SO_REUSEADDR (rebinding over TIME_WAIT): cpp-httplib's default adds SO_REUSEPORT, with
    // which a second server on the same port starts silently and steals half the connections.
    svr.set_socket_options([](socket_t sock) {
        int yes = 1;
        ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    });
    svr.set_payload_max_length(1 << 20);
    svr.set_keep_alive_max_count(1000);
    svr.set_tcp_nodelay(true);  // else Nagle + delayed ACKs add ~40 ms to each small answer
    svr.set_read_timeout(10);
    svr.set_write_timeout(10);

    auto send_json = [](httplib::Response& res, int status, const ojson& j) {
        res.status = status;
        res.set_content(j.dump(), "application/json");
    };
    auto send_error = [](httplib::Response& res, int status, const std::string& field,
                         const std::string& message) {
        res.status = status;
        res.set_content(error_body(field, message), "application/json");
    };

    // Which Host and Origin values are this server's own (DNS rebinding, cross-site requests):
    // the address it listens on (for loopback: 127.0.0.1, localhost and [::1]) with its port, any
    // IP literal when it listens on every address, and what --allow-origin names.
    int listen_port = 0;  // known once bound
    auto lower = [](std::string t) {
        for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        return t;
    };
    const bool any_address = options.bind == "0.0.0.0" || options.bind == "::";
    std::vector<std::string> allowed_origins;
    for (auto o : options.allow_origins) {
        o = lower(o);
        while (!o.empty() && o.back() == '/') o.pop_back();
        allowed_origins.push_back(o);
    }
    auto host_allowed = [&](const std::string& host_header) {
        const std::string h = lower(host_header);
        const std::string port = ":" + std::to_string(listen_port);
        std::vector<std::string> own;
        if (loopback)
            own = {"127.0.0.1", "localhost", "[::1]"};
        else if (options.bind.find(':') != std::string::npos)
            own = {"[" + lower(options.bind) + "]"};
        else
            own = {lower(options.bind)};
        for (const auto& o : own)
            if (h == o + port || (listen_port == 80 && h == o)) return true;
        for (const auto& o : allowed_origins)
            if (h == o.substr(o.find("://") + 3)) return true;
        if (any_address) {  // an IP literal with this port: no DNS name to rebind
            if (h.size() <= port.size() || h.compare(h.size() - port.size(), port.size(), port))
                return false;
            std::string ip = h.substr(0, h.size() - port.size());
            if (ip.size() > 2 && ip.front() == '[' && ip.back() == ']')
                ip = ip.substr(1, ip.size() - 2);
            unsigned char buf[sizeof(in6_addr)];
            return ::inet_pton(AF_INET, ip.c_str(), buf) == 1 ||
                   ::inet_pton(AF_INET6, ip.c_str(), buf) == 1;
        }
        return false;
    };
    constexpr std::size_t kMaxBody = 1 << 20;
    // Before any body is read: the Host and the Origin, and what a body may be (a refused one
    // is never read: the connection is closed after the answer).
    svr.set_pre_routing_handler([&](const httplib::Request& req, httplib::Response& res) {
        auto refuse = [&](int status, const std::string& field, const std::string& message) {
            GatedServer::close_connection_after_answer();
            res.set_header("Connection", "close");
            send_error(res, status, field, message);
            return httplib::Server::HandlerResponse::Handled;
        };
        const auto hosts = header_values(req, "Host");
        if (hosts.size() > 1) return refuse(400, "Host", "Host: given more than once");
        if (!hosts.empty() && !host_allowed(hosts[0]))
            return refuse(403, "Host",
                          fmt::format("Host: '{}' is not this server's address (a name the "
                                      "server should answer to goes in --allow-origin)",
                                      capped(hosts[0], 100)));
        const auto origins = header_values(req, "Origin");
        if (!origins.empty()) {
            std::string o = origins.size() == 1 ? lower(origins[0]) : std::string();
            while (!o.empty() && o.back() == '/') o.pop_back();
            const bool same_origin = hosts.size() == 1 && o == "http://" + lower(hosts[0]);
            const bool allowed = std::find(allowed_origins.begin(), allowed_origins.end(), o) !=
                                 allowed_origins.end();
            if (!(same_origin || allowed))
                return refuse(403, "Origin",
                              fmt::format("Origin: '{}' may not use this server (see "
                                          "--allow-origin)",
                                          capped(origins.empty() ? "" : origins[0], 100)));
        }
        for (const auto& e : header_values(req, "Content-Encoding"))
            if (lower(e) != "identity")
                return refuse(415, "Content-Encoding",
                              fmt::format("Content-Encoding: '{}' is not accepted; send the "
                                          "body as it is",
                                          capped(e, 40)));
        bool chunked = false;
        for (const auto& t : header_values(req, "Transfer-Encoding")) {
            if (lower(t) != "chunked")
                return refuse(501, "Transfer-Encoding",
                              fmt::format("Transfer-Encoding: '{}' is not accepted (chunked is)",
                                          capped(t, 40)));
            chunked = true;
        }
        std::uint64_t length = 0;
        const auto lengths = header_values(req, "Content-Length");
        if (lengths.size() > 1 || (chunked && !lengths.empty()))
            return refuse(400, "Content-Length", "Content-Length: ambiguous framing");
        if (!lengths.empty()) {
            const auto v = parse_id(lengths[0]);
            if (!v || lengths[0].empty())
                return refuse(400, "Content-Length", "Content-Length: not a number");
            length = static_cast<std::uint64_t>(*v);
            if (length > kMaxBody) return refuse(413, "body", "body: larger than 1 MiB");
        }
        if (req.method == "POST") {
            // A cross-site form or a no-preflight fetch cannot send application/json.
            const auto types = header_values(req, "Content-Type");
            const std::string type = types.size() == 1 ? lower(types[0]) : std::string();
            const bool json = type.rfind("application/json", 0) == 0 &&
                              (type.size() == 16 || type[16] == ';' || type[16] == ' ');
            if (!json)
                return refuse(415, "Content-Type", "Content-Type: a POST must be application/json");
        } else if (chunked || length > 0) {
            return refuse(400, "body", fmt::format("body: a {} request has none", req.method));
        }
        return httplib::Server::HandlerResponse::Unhandled;
    });

    auto authorized = [&](const httplib::Request& req, httplib::Response& res) {
        if (token.empty()) return true;
        const auto auth = header_values(req, "Authorization");
        if (auth.size() == 1 && same_secret(auth[0], "Bearer " + token)) return true;
        res.set_header("WWW-Authenticate", "Bearer");
        send_error(res, 401, "Authorization",
                   auth.empty() ? "Authorization: a Bearer token is required"
                                : "Authorization: the token is not valid");
        return false;
    };
    // A POST's body, read up to 1 MiB whatever its framing (a chunked body has no length
    // up front); over that, 413 and the connection closed.
    using BodyHandler =
        std::function<void(const httplib::Request&, httplib::Response&, const std::string&)>;
    auto post_route = [&](const std::string& pattern, BodyHandler handler) {
        svr.Post(pattern, [&, handler](const httplib::Request& req, httplib::Response& res,
                                       const httplib::ContentReader& reader) {
            std::string body;
            bool too_big = false;
            const bool read = reader([&](const char* data, std::size_t n) {
                if (body.size() + n > kMaxBody) {
                    too_big = true;
                    return false;
                }
                body.append(data, n);
                return true;
            });
            if (too_big || !read) {
                GatedServer::close_connection_after_answer();
                res.set_header("Connection", "close");
                return too_big ? send_error(res, 413, "body", "body: larger than 1 MiB")
                               : send_error(res, 400, "body", "body: cannot read the request");
            }
            if (!authorized(req, res)) return;
            handler(req, res, body);
        });
        svr.Post(pattern, [&, handler](const httplib::Request& req, httplib::Response& res) {
            if (!authorized(req, res)) return;
            handler(req, res, req.body);
        });
    };

    // The token is checked inside each /v1 handler, after the body was read.
    auto guarded = [&](httplib::Server::Handler handler) -> httplib::Server::Handler {
        return [&, handler](const httplib::Request& req, httplib::Response& res) {
            if (authorized(req, res)) handler(req, res);
        };
    };
    svr.set_error_handler(httplib::Server::HandlerWithResponse([&](const httplib::Request&,
                                                                   httplib::Response& res) {
        if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
        if (res.status == 413)
            send_error(res, 413, "body", "body: larger than 1 MiB");
        else if (res.status == 400)
            send_error(
                res, 400, "body",
                "body: cannot read the request (a POST needs a Content-Length, e.g. curl -d '')");
        else if (res.status == 404)
            send_error(res, 404, "", "no such resource");
        else
            send_error(res, res.status, "", fmt::format("HTTP status {}", res.status));
        return httplib::Server::HandlerResponse::Handled;
    }));
    svr.set_exception_handler(
        [&](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
            std::string what = "internal error";
            try {
                if (ep) std::rethrow_exception(ep);
            } catch (const std::exception& e) {
                what = e.what();
            } catch (...) {
            }
            spdlog::error("request failed: {}", what);
            send_error(res, 500, "", what);
        });

    for (const auto& [route, asset] : assets) {
        svr.Get(route, [&asset = asset](const httplib::Request&, httplib::Response& res) {
            res.set_header("Cache-Control", "no-cache");
            res.set_content(asset.content, asset.type.c_str());
        });
    }

    post_route(
        "/v1/jobs", [&](const httplib::Request&, httplib::Response& res, const std::string& text) {
            ojson body;
            try {
                body = parse_strict_json(text, "body", kMaxNesting);
            } catch (const InputError& e) {
                return send_error(res, 400, "body", e.what());
            }
            try {
                const ojson j = service.submit(body);
                res.set_header("Location", fmt::format("/v1/jobs/{}", j["id"].get<std::int64_t>()));
                send_json(res, 201, j);
            } catch (const RequestError& e) {
                if (e.status == 429) res.set_header("Retry-After", "1");
                send_error(res, e.status, e.field, e.message);
            }
        });

    svr.Get("/v1/jobs", guarded([&](const httplib::Request& req, httplib::Response& res) {
                const std::string status = req.get_param_value("status");
                if (!status.empty() && !is_status(status))
                    return send_error(res, 400, "status",
                                      fmt::format("status: must be one of queued, running, done, "
                                                  "failed, cancelled, interrupted; got '{}'",
                                                  status));
                std::size_t limit = 100;
                if (req.has_param("limit")) {
                    const auto v = parse_id(req.get_param_value("limit"));
                    if (!v || *v < 1 || *v > 1000)
                        return send_error(res, 400, "limit",
                                          "limit: must be an integer in 1..1000");
                    limit = static_cast<std::size_t>(*v);
                }
                // Pages: ?before=ID lists the jobs below ID; next_before is the next page's.
                std::int64_t before = std::numeric_limits<std::int64_t>::max();
                if (req.has_param("before")) {
                    const auto v = parse_id(req.get_param_value("before"));
                    if (!v || req.get_param_value("before").empty())
                        return send_error(res, 400, "before",
                                          "before: must be a job id (the next_before of a page)");
                    before = *v;
                }
                // Summaries only: an inline scenario or a result can be megabytes each.
                auto rows = store.summaries(status, limit + 1, before);
                const bool more = rows.size() > limit;
                if (more) rows.resize(limit);
                ojson jobs = ojson::array();
                for (auto& r : rows) {
                    service.overlay(r);
                    if (!status.empty() && r.status != status) continue;  // its end came since
                    jobs.push_back(summary_json(r));
                }
                send_json(res, 200,
                          ojson{{"jobs", std::move(jobs)},
                                {"next_before", more ? ojson(rows.back().id) : ojson(nullptr)}});
            }));

    auto find_job = [&](const httplib::Request& req,
                        httplib::Response& res) -> std::optional<JobRecord> {
        const auto id = parse_id(req.matches[1]);
        std::optional<JobRecord> rec = id ? store.get(*id) : std::nullopt;
        if (rec) service.overlay(*rec);
        if (!rec)
            send_error(res, 404, "id", fmt::format("id: no job {}", std::string(req.matches[1])));
        return rec;
    };

    svr.Get(R"(/v1/jobs/(\d+))", guarded([&](const httplib::Request& req, httplib::Response& res) {
                if (const auto rec = find_job(req, res)) send_json(res, 200, job_json(*rec, true));
            }));

    svr.Get(R"(/v1/jobs/(\d+)/history)",
            guarded([&](const httplib::Request& req, httplib::Response& res) {
                const auto rec = find_job(req, res);
                if (!rec) return;
                opt::Result r;
                r.algorithm = rec->algorithm;
                gain_names_of(rec->request, r.names);
                r.history = store.history(rec->id);
                if (!r.history.empty()) r.best_x = r.history.back().best_x;
                const std::string format = req.get_param_value("format");
                const bool json = format == "json" ||
                                  (format.empty() && req.get_header_value("Accept").find("json") !=
                                                         std::string::npos);
                if (!format.empty() && format != "json" && format != "csv")
                    return send_error(res, 400, "format", "format: must be csv or json");
                if (json)
                    res.set_content(opt::history_json(r), "application/json");
                else
                    res.set_content(opt::history_csv(r), "text/csv");
            }));

    svr.Get(
        R"(/v1/jobs/(\d+)/events)",
        guarded([&](const httplib::Request& req, httplib::Response& res) {
            const auto rec = find_job(req, res);
            if (!rec) return;
            res.set_header("Cache-Control", "no-cache");
            res.set_header("X-Accel-Buffering", "no");
            auto live = service.live(rec->id);
            if (!live) {  // ended (or left from before a restart): the stored history, then the end
                auto now = store.get(rec->id);
                if (now) service.overlay(*now);
                std::string body;
                std::size_t i = 0;
                for (const auto& row : store.history(rec->id))
                    body += sse_event("progress", row_json(row), i++);
                body += sse_event("end", ojson{{"status", now ? now->status : rec->status}});
                res.set_content(body, "text/event-stream");
                return;
            }
            if (sse_clients.fetch_add(1) >= max_sse) {
                sse_clients.fetch_sub(1);
                return send_error(res, 503, "", "too many event streams open; try again later");
            }
            auto next = std::make_shared<std::size_t>(0);
            res.set_chunked_content_provider(
                "text/event-stream",
                [live, next, &service](std::size_t, httplib::DataSink& sink) {
                    std::vector<opt::HistoryRow> rows;
                    bool ended = false;
                    std::string status;
                    {
                        std::unique_lock lk(live->m);
                        live->cv.wait_for(lk, std::chrono::seconds(1),
                                          [&] { return live->rows.size() > *next || live->ended; });
                        rows.assign(live->rows.begin() + static_cast<std::ptrdiff_t>(*next),
                                    live->rows.end());
                        ended = live->ended;
                        status = live->status;
                    }
                    std::string out;
                    for (const auto& row : rows)
                        out += sse_event("progress", row_json(row), (*next)++);
                    if (ended) out += sse_event("end", ojson{{"status", status}});
                    if (out.empty()) out = ": keep-alive\n\n";
                    if (!sink.write(out.data(), out.size())) return false;
                    if (ended || service.stopping()) sink.done();
                    return true;
                },
                [&sse_clients](bool) { sse_clients.fetch_sub(1); });
        }));

    // Every live job's progress on one stream (a browser opens at most six connections to a
    // server: one stream per job froze the dashboard at six live jobs). Each event names its job:
    //   event: status    data: {"job": ID, "status": "queued" | "running"}
    //   event: progress  data: {"job": ID, "index": N, iteration, evaluations, ...}  (N from 0)
    //   event: end       data: {"job": ID, "status": final status}
    // A job that is live when the stream opens comes with all its rows so far; a job that ended
    // before is not on it (its history is at /v1/jobs/ID/history).
    svr.Get("/v1/events", guarded([&](const httplib::Request&, httplib::Response& res) {
                if (sse_clients.fetch_add(1) >= max_sse) {
                    sse_clients.fetch_sub(1);
                    return send_error(res, 503, "", "too many event streams open; try again later");
                }
                res.set_header("Cache-Control", "no-cache");
                res.set_header("X-Accel-Buffering", "no");
                struct Cursor {
                    std::shared_ptr<LiveJob> live;
                    std::size_t next = 0;
                    std::string status;
                };
                struct Mux {
                    std::map<std::int64_t, Cursor> jobs;
                    std::uint64_t seen = 0;
                    bool first = true;
                };
                auto mux = std::make_shared<Mux>();
                res.set_chunked_content_provider(
                    "text/event-stream",
                    [mux, &service](std::size_t, httplib::DataSink& sink) {
                        // The version before the snapshot: a change during it wakes the next.
                        mux->seen = service.wait_change(
                            mux->seen, std::chrono::milliseconds(mux->first ? 0 : 1000));
                        mux->first = false;
                        for (auto& [id, live] : service.live_jobs())
                            if (!mux->jobs.count(id)) mux->jobs[id] = Cursor{live, 0, ""};
                        std::string out;
                        for (auto it = mux->jobs.begin(); it != mux->jobs.end();) {
                            const std::int64_t id = it->first;
                            Cursor& c = it->second;
                            std::vector<opt::HistoryRow> rows;
                            bool ended = false;
                            std::string status;
                            {
                                std::lock_guard lk(c.live->m);
                                rows.assign(
                                    c.live->rows.begin() + static_cast<std::ptrdiff_t>(c.next),
                                    c.live->rows.end());
                                ended = c.live->ended;
                                status = c.live->status;
                            }
                            if (!ended && status != c.status)
                                out += sse_event("status", ojson{{"job", id}, {"status", status}});
                            c.status = status;
                            for (const auto& row : rows) {
                                ojson j = ojson{{"job", id}, {"index", c.next++}};
                                j.update(row_json(row));
                                out += sse_event("progress", j);
                            }
                            if (ended) {
                                out += sse_event("end", ojson{{"job", id}, {"status", status}});
                                it = mux->jobs.erase(it);
                            } else {
                                ++it;
                            }
                        }
                        if (out.empty()) out = ": keep-alive\n\n";
                        if (!sink.write(out.data(), out.size())) return false;
                        if (service.stopping()) sink.done();
                        return true;
                    },
                    [&sse_clients](bool) { sse_clients.fetch_sub(1); });
            }));

    post_route(R"(/v1/jobs/(\d+)/cancel)", [&](const httplib::Request& req, httplib::Response& res,
                                               const std::string&) {
        const auto rec = find_job(req, res);
        if (!rec) return;
        const auto status = service.cancel(rec->id);
        if (!status) {
            auto now = store.get(rec->id);
            if (now) service.overlay(*now);
            return send_error(res, 409, "id",
                              fmt::format("id: job {} has already ended ({})", rec->id,
                                          now ? now->status : rec->status));
        }
        send_json(res, 202,
                  ojson{{"id", rec->id}, {"status", *status}, {"cancel_requested", true}});
    });

    svr.Get("/v1/health", guarded([&](const httplib::Request&, httplib::Response& res) {
                send_json(res, 200,
                          ojson{{"status", "ok"},
                                {"version", kVersion},
                                {"workers", options.workers},
                                {"queue_limit", options.queue_limit},
                                {"queued", service.queued()},
                                {"running", service.running()},
                                {"uptime_s", now_s() - started}});
            }));
    svr.Get("/v1/algos", guarded([&](const httplib::Request&, httplib::Response& res) {
                ojson a = ojson::array();
                for (const auto& x : opt::list_algorithms())
                    a.push_back({{"name", x.name}, {"summary", x.summary}});
                send_json(res, 200, ojson{{"algos", std::move(a)}});
            }));
    svr.Get("/v1/controllers", guarded([&](const httplib::Request&, httplib::Response& res) {
                send_json(res, 200, ojson{{"controllers", app::controllers_json()}});
            }));
    svr.Get("/v1/scenarios", guarded([&](const httplib::Request&, httplib::Response& res) {
                ojson a = ojson::array();
                for (const auto& name : shipped_scenarios(scenario_dir)) {
                    try {
                        const Scenario s = load_scenario(
                            (std::filesystem::path(scenario_dir) / (name + ".json")).string());
                        a.push_back({{"name", name},
                                     {"description", s.description},
                                     {"horizon", s.horizon},
                                     {"dt", s.dt},
                                     {"variants", s.plant_variants.size()}});
                    } catch (const std::exception& e) {
                        a.push_back({{"name", name}, {"error", e.what()}});
                    }
                }
                send_json(res, 200, ojson{{"scenarios", std::move(a)}});
            }));

    const int port = options.port == 0
                         ? svr.bind_to_any_port(options.bind)
                         : (svr.bind_to_port(options.bind, options.port) ? options.port : -1);
    if (port < 0)
        throw std::runtime_error(fmt::format("cannot listen on {}:{}", options.bind, options.port));
    listen_port = port;
    widen_listen_backlog(port);

    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    std::signal(SIGPIPE, SIG_IGN);

    service.start(queued);
    std::thread http([&] { svr.listen_after_bind(); });
    std::printf("tuner serve: listening on http://%s:%d (db %s, %d worker(s), queue limit %d%s)\n",
                options.bind.c_str(), port, options.db.c_str(), options.workers,
                options.queue_limit, token.empty() ? "" : ", token required");
    std::fflush(stdout);
    if (!queued.empty()) spdlog::info("{} queued job(s) from the store", queued.size());

    while (!g_stop_signal.load() && !(stop && stop->load()))
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    spdlog::info("stopping");
    service.shutdown();
    svr.stop();
    http.join();
    svr.shut_down();
    std::printf("tuner serve: stopped\n");
    std::fflush(stdout);
    return app::kExitOk;
}

}  // namespace pendulum::serve
