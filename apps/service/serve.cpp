#include "apps/service/serve.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <netinet/in.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <thread>

#include "apps/common/app_common.hpp"
#include "apps/common/job_fields.hpp"
#include "apps/service/routes.hpp"
#include "core/errors.hpp"
#include "core/json_reader.hpp"

namespace pendulum::serve {

namespace {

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

std::uint64_t job_evaluations(const JobRequest& job) {
    if (job.tune.budget.max_evals) return *job.tune.budget.max_evals;
    return app::probe_algorithm(job.tune)->default_max_evals(
        controller_info(job.tune.controller).dimension());
}

double job_work(const JobRequest& job) {
    const double variants =
        static_cast<double>(std::max<std::size_t>(1, job.tune.scenario.plant_variants.size()));
    return variants * static_cast<double>(job.tune.scenario.steps) *
           static_cast<double>(job_evaluations(job));
}

namespace {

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

// One server per job store: two would run the same queued job twice and interleave its history.
// The lock (flock on the database file) goes with the process, a crash included.
class StoreLock {
  public:
    explicit StoreLock(const std::string& db)
        : fd_(::open(db.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
        if (fd_ < 0)
            throw std::runtime_error(
                fmt::format("--db: {}: cannot open: {}", db, std::strerror(errno)));
        if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
            const int err = errno;
            ::close(fd_);
            throw std::runtime_error(
                err == EWOULDBLOCK
                    ? fmt::format("--db: {}: another tuner serve is using this job store", db)
                    : fmt::format("--db: {}: cannot lock: {}", db, std::strerror(err)));
        }
    }
    ~StoreLock() { ::close(fd_); }
    StoreLock(const StoreLock&) = delete;
    StoreLock& operator=(const StoreLock&) = delete;

  private:
    int fd_;
};

GateLimits gate_limits(const ServeOptions& options) {
    GateLimits limits;
    limits.threads = options.http_threads;
    limits.head_timeout_s = options.header_timeout_s;
    limits.max_per_client = options.max_client_connections;
    return limits;
}

void configure_sockets(GatedServer& svr) {
    // Only SO_REUSEADDR (rebinding over TIME_WAIT): cpp-httplib's default adds SO_REUSEPORT, with
    // which a second server on the same port starts silently and steals half the connections.
    svr.set_socket_options([](socket_t sock) {
        int yes = 1;
        ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    });
    svr.set_payload_max_length(kMaxBodyBytes);
    svr.set_keep_alive_max_count(1000);
    svr.set_tcp_nodelay(true);  // else Nagle + delayed ACKs add ~40 ms to each small answer
    svr.set_read_timeout(10);
    svr.set_write_timeout(10);
}

int bind_port(GatedServer& svr, const ServeOptions& options) {
    const int port = options.port == 0
                         ? svr.bind_to_any_port(options.bind)
                         : (svr.bind_to_port(options.bind, options.port) ? options.port : -1);
    if (port < 0)
        throw std::runtime_error(fmt::format("cannot listen on {}:{}", options.bind, options.port));
    widen_listen_backlog(port);
    return port;
}

// The listen loop: the workers start, the server answers on its own thread, and this one waits
// for a stop. The first SIGINT/SIGTERM (app_common's cancel handlers) stops cleanly, a second
// one ends the process at once (the job store is transactional: a job then running is found
// "interrupted" at the next start).
int serve_until_stopped(GatedServer& svr, Service& service, const std::vector<std::int64_t>& queued,
                        const ServeOptions& options, int port, bool token_required,
                        const std::atomic<bool>* stop) {
    app::install_cancel_handlers();
    std::signal(SIGPIPE, SIG_IGN);
    service.start(queued);
    std::thread http([&] { svr.listen_after_bind(); });
    std::printf("tuner serve: listening on http://%s:%d (db %s, %d worker(s), queue limit %d%s)\n",
                options.bind.c_str(), port, options.db.c_str(), options.workers,
                options.queue_limit, token_required ? ", token required" : "");
    std::fflush(stdout);
    if (!queued.empty()) spdlog::info("{} queued job(s) from the store", queued.size());
    while (!app::cancel_flag()->load() && !(stop && stop->load()))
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

}  // namespace

int run_serve(const ServeOptions& options, std::atomic<bool>* stop) {
    validate_serve_options(options);
    const std::string token = options.token_file.empty()
                                  ? std::string()
                                  : app::read_token_file("--token-file", options.token_file);
    OriginPolicy policy(options.bind, options.allow_origins);
    if (!policy.loopback() && token.empty())
        spdlog::warn(
            "serving on {} without --token-file: anyone who reaches this address can submit jobs",
            options.bind);
    const StoreLock lock(options.db);
    JobStore store(options.db);
    const std::vector<std::int64_t> queued = store.recover(options.resume);
    const std::string scenario_dir = app::shipped_dir(app::Shipped::scenarios);
    Service service(options, store, scenario_dir);
    const auto assets = load_assets();

    GatedServer svr(gate_limits(options));
    configure_sockets(svr);
    RouteContext ctx{svr, service, store, options, token, scenario_dir, now_s()};
    ctx.max_sse = std::max(1, options.http_threads - 16);
    install_request_screen(svr, policy);
    install_error_handlers(svr);
    add_dashboard_routes(svr, assets);
    add_job_routes(ctx);
    add_event_routes(ctx);
    add_info_routes(ctx);

    const int port = bind_port(svr, options);
    policy.set_port(port);  // the Host and Origin checks need it
    return serve_until_stopped(svr, service, queued, options, port, !token.empty(), stop);
}

}  // namespace pendulum::serve
