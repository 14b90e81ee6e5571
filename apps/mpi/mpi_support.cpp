#include "apps/mpi/mpi_support.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string_view>
#include <thread>

#include "apps/common/app_common.hpp"
#include "apps/suite/suite.hpp"

#ifdef TUNER_WITH_MPI
#include <mpi.h>
#endif

namespace pendulum::app::mpi {

std::string World::host(int r) const {
    if (r >= 0 && static_cast<std::size_t>(r) < hosts.size() &&
        !hosts[static_cast<std::size_t>(r)].empty())
        return hosts[static_cast<std::size_t>(r)];
    return "?";
}

namespace {

std::atomic<bool> g_lost{false};
[[maybe_unused]] bool g_initialised_here = false;  // MPI_Init was called by init()
std::string g_program = "tuner";                   // for the lost-rank line; set by Phases
std::atomic<double> g_latency_s{-1};               // < 0: not read from the environment yet

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

double env_seconds(const char* name, double scale, double fallback) {
    const char* v = std::getenv(name);
    if (!v || !*v) return fallback;
    char* end = nullptr;
    const double x = std::strtod(v, &end);
    return (end && *end == '\0' && std::isfinite(x) && x >= 0) ? x * scale : fallback;
}

// Rank 0 declares a silent rank lost after this long without any signal (README).
[[maybe_unused]] double stall_s() { return env_seconds("TUNER_MPI_STALL_S", 1.0, 60.0); }

// Sleeps until steady_clock reads t (seconds), if it does not yet: nanosleep, then a spin for
// the last 100 µs. (On a loaded machine a sleeping thread may wake milliseconds late; the
// latency emulation is only as exact as the machine is quiet.)
[[maybe_unused]] void wait_until(double t) {
    // Sleeps of tens of µs need a timer slack (per thread) well below Linux's default 50 µs.
    thread_local const bool fine_slack = prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL) == 0;
    (void)fine_slack;
    const double dt = t - now_s() - 100e-6;
    if (dt > 0) {
        const auto ns = static_cast<long long>(dt * 1e9);
        timespec ts{};
        ts.tv_sec = static_cast<time_t>(ns / 1000000000);
        ts.tv_nsec = static_cast<long>(ns % 1000000000);
        nanosleep(&ts, nullptr);
    }
    while (now_s() < t) {
    }
}

}  // namespace

bool lost() { return g_lost.load(); }

double emulated_latency_s() {
    if (g_latency_s.load() < 0) set_emulated_latency(env_seconds("TUNER_MPI_DELAY_US", 1e-6, 0.0));
    return g_latency_s.load();
}

void set_emulated_latency(double seconds) { g_latency_s = seconds > 0 ? seconds : 0; }

std::pair<std::size_t, std::size_t> share_of(std::size_t jobs, int rank, int size) {
    const auto s = static_cast<std::size_t>(size), r = static_cast<std::size_t>(rank);
    return {jobs * r / s, jobs * (r + 1) / s};
}

bool fault_injected(const World& world, const char* phase) {
    const char* spec = std::getenv("TUNER_MPI_FAULT");
    if (!spec) return false;
    const std::string_view s(spec), p(phase);
    if (s.size() <= p.size() + 1 || s.substr(0, p.size()) != p || s[p.size()] != ':') return false;
    return std::atoi(spec + p.size() + 1) == world.rank;
}

// ---------------------------------------------------------------------------------------------
// Run records as bytes: integers and doubles as their 8-byte patterns, strings and vectors with a
// length first. Both ends are the same binary, so no byte-order or padding question arises.

namespace {

class Writer {
  public:
    void u64(std::uint64_t x) { raw(&x, sizeof x); }
    void f64(double x) { raw(&x, sizeof x); }
    void str(const std::string& s) {
        u64(s.size());
        raw(s.data(), s.size());
    }
    void vec(const std::vector<double>& v) {
        u64(v.size());
        raw(v.data(), v.size() * sizeof(double));
    }
    std::string take() { return std::move(out_); }

  private:
    void raw(const void* p, std::size_t n) { out_.append(static_cast<const char*>(p), n); }
    std::string out_;
};

class Reader {
  public:
    explicit Reader(const std::string& in) : in_(in) {}
    std::uint64_t u64() {
        std::uint64_t x;
        raw(&x, sizeof x);
        return x;
    }
    double f64() {
        double x;
        raw(&x, sizeof x);
        return x;
    }
    std::string str() {
        const std::size_t n = count(1);
        std::string s(in_.substr(pos_, n));
        pos_ += n;
        return s;
    }
    std::vector<double> vec() {
        std::vector<double> v(count(sizeof(double)));
        raw(v.data(), v.size() * sizeof(double));
        return v;
    }
    std::size_t count(std::size_t item) {
        const std::uint64_t n = u64();
        if (n > (in_.size() - pos_) / item)
            throw std::runtime_error("MPI: a run record is truncated");
        return static_cast<std::size_t>(n);
    }
    bool at_end() const { return pos_ == in_.size(); }

  private:
    void raw(void* p, std::size_t n) {
        if (in_.size() - pos_ < n) throw std::runtime_error("MPI: a run record is truncated");
        std::memcpy(p, in_.data() + pos_, n);
        pos_ += n;
    }
    const std::string& in_;
    std::size_t pos_ = 0;
};

}  // namespace

std::string pack_record(const RunRecord& rec) {
    Writer w;
    w.u64(rec.problem);
    w.u64(rec.algorithm);
    w.u64(rec.seed);
    w.u64(static_cast<std::uint64_t>(rec.status));
    const opt::Result& r = rec.result;
    w.str(r.algorithm);
    w.vec(r.best_x);
    w.f64(r.best_cost);
    w.u64(r.evaluations);
    w.f64(r.wall_time_s);
    w.u64(static_cast<std::uint64_t>(r.stop_reason));
    w.u64(r.names.size());
    for (const auto& n : r.names) w.str(n);
    w.u64(r.history.size());
    for (const auto& row : r.history) {
        w.u64(row.iteration);
        w.u64(row.evaluations);
        w.f64(row.wall_time_s);
        w.f64(row.best_cost);
        w.vec(row.best_x);
    }
    w.u64(r.improvements.size());
    for (const auto& imp : r.improvements) {
        w.u64(imp.evaluation);
        w.f64(imp.cost);
    }
    w.f64(r.last_cost);
    w.vec(r.evaluation_costs);
    return w.take();
}

void unpack_record(const std::string& bytes, RunRecord& rec) {
    Reader in(bytes);
    rec.problem = in.u64();
    rec.algorithm = in.u64();
    rec.seed = in.u64();
    rec.status = static_cast<RunStatus>(in.u64());
    opt::Result& r = rec.result;
    r.algorithm = in.str();
    r.best_x = in.vec();
    r.best_cost = in.f64();
    r.evaluations = in.u64();
    r.wall_time_s = in.f64();
    r.stop_reason = static_cast<opt::StopReason>(in.u64());
    r.names.resize(in.count(8));
    for (auto& n : r.names) n = in.str();
    r.history.resize(in.count(40));
    for (auto& row : r.history) {
        row.iteration = in.u64();
        row.evaluations = in.u64();
        row.wall_time_s = in.f64();
        row.best_cost = in.f64();
        row.best_x = in.vec();
    }
    r.improvements.resize(in.count(16));
    for (auto& imp : r.improvements) {
        imp.evaluation = in.u64();
        imp.cost = in.f64();
    }
    r.last_cost = in.f64();
    r.evaluation_costs = in.vec();
    if (!in.at_end()) throw std::runtime_error("MPI: a run record has trailing bytes");
}

// ---------------------------------------------------------------------------------------------

#ifdef TUNER_WITH_MPI

bool built_with_mpi() { return true; }

namespace {

void short_sleep() {
    timespec ts{0, 20000};
    nanosleep(&ts, nullptr);
}

// Every MPI call of a process happens on one thread of its own, the MPI thread, which also calls
// MPI_Init_thread and MPI_Finalize; the program's threads hand it work. The reason: once a peer
// has died, OpenMPI can block inside any call (the TCP transport relays its "peer hung up" message
// to mpirun and waits for an answer that never comes while mpirun ends the job), and rank 0 must
// still be able to finish the batch, print its line and write its output.
class MpiThread {
  public:
    MpiThread() : thread_([this] { loop(); }) {}
    // Runs f on the MPI thread and waits for it; its exception is rethrown here.
    void call(const std::function<void()>& f) {
        if (!call_for(f, -1)) throw std::logic_error("MPI thread: a call timed out");
    }
    // The same, waiting at most timeout_s (< 0: no limit); false if f has not returned by then.
    bool call_for(const std::function<void()>& f, double timeout_s) {
        auto done = std::make_shared<Done>();
        post([f, done] {
            std::exception_ptr error;
            try {
                f();
            } catch (...) {
                error = std::current_exception();
            }
            std::lock_guard lock(done->mutex);
            done->error = error;
            done->finished = true;
            done->changed.notify_all();
        });
        std::unique_lock lock(done->mutex);
        if (timeout_s < 0)
            done->changed.wait(lock, [&] { return done->finished; });
        else if (!done->changed.wait_for(lock, std::chrono::duration<double>(timeout_s),
                                         [&] { return done->finished; }))
            return false;
        if (done->error) std::rethrow_exception(done->error);
        return true;
    }
    // Runs f on the MPI thread later; does not wait.
    void post(std::function<void()> f) {
        std::lock_guard lock(mutex_);
        tasks_.push_back(std::move(f));
        changed_.notify_all();
    }
    // After the last call: the thread ends and is joined.
    void quit() {
        {
            std::lock_guard lock(mutex_);
            quit_ = true;
            changed_.notify_all();
        }
        thread_.join();
    }

  private:
    struct Done {
        std::mutex mutex;
        std::condition_variable changed;
        bool finished = false;
        std::exception_ptr error;
    };
    void loop() {
        for (;;) {
            std::function<void()> task;
            {
                std::unique_lock lock(mutex_);
                changed_.wait(lock, [&] { return quit_ || !tasks_.empty(); });
                if (tasks_.empty()) return;
                task = std::move(tasks_.front());
                tasks_.pop_front();
            }
            task();
        }
    }
    std::mutex mutex_;
    std::condition_variable changed_;
    std::deque<std::function<void()>> tasks_;
    bool quit_ = false;
    std::thread thread_;
};

// Never destroyed: after a lost rank the thread may be stuck inside MPI, and the process ends
// with _Exit instead.
MpiThread* g_mpi = nullptr;

// The SIGINT/SIGTERM flag the evaluator or the exchange was given (app_common's cancel_flag()).
const std::atomic<bool>* g_stop = nullptr;
World g_world;  // this process's, once init() has run

// After SIGINT/SIGTERM, how long rank 0 waits for a rank that has not answered (live ranks answer
// at once: mpirun signals all of them, and mpirun's SIGKILL follows a second later).
constexpr double kGraceS = 0.25;

// Runs f on the MPI thread and waits, but once the stop signal has come, only kGraceS more:
// false if f has not returned by then (the MPI library is stuck on a lost peer).
bool call_until_stopped(const std::function<void()>& f) {
    auto done = std::make_shared<std::atomic<bool>>(false);
    auto error = std::make_shared<std::exception_ptr>();
    g_mpi->post([f, done, error] {
        try {
            f();
        } catch (...) {
            *error = std::current_exception();
        }
        done->store(true);
    });
    double signal_at = -1;
    for (;;) {
        if (done->load()) {
            if (*error) std::rethrow_exception(*error);
            return true;
        }
        const double t = now_s();
        if (g_stop && g_stop->load() && signal_at < 0) signal_at = t;
        if (signal_at >= 0 && t - signal_at > kGraceS) return false;
        short_sleep();
    }
}

void check(int rc, const char* what) {
    if (rc != MPI_SUCCESS)
        throw std::runtime_error(fmt::format("MPI: {} failed (error {})", what, rc));
}

int to_int(std::size_t n, const char* what) {
    if (n > static_cast<std::size_t>(std::numeric_limits<int>::max()))
        throw std::runtime_error(
            fmt::format("MPI: {} too large for one message ({} items)", what, n));
    return static_cast<int>(n);
}

bool launched_by_mpi() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
        if (std::getenv(v)) return true;
    return false;
}

// Message tags. A batch message is doubles: kind, gain-vector count, batch number, send time,
// then the gains; a share is doubles: batch number, send time, then one cost per job (NaN for a
// diverged plant). A run record is bytes: the run's index (8 bytes), then pack_record's bytes; a
// heartbeat is one byte.
constexpr int kTagBatch = 11, kTagShare = 12, kTagRecord = 21, kTagBeat = 22;
constexpr double kStop = 0, kEvaluate = 1;
constexpr std::size_t kBatchHead = 4, kShareHead = 2;

std::string rank_list(const World& w, const std::vector<int>& ranks) {
    std::string s;
    for (std::size_t k = 0; k < ranks.size(); ++k) {
        if (k) s += ", ";
        s += fmt::format("rank {} on {}", ranks[k], w.host(ranks[k]));
    }
    return s;
}

// The one line rank 0 prints when it declares ranks lost.
void print_lost(const World& w, const std::vector<int>& ranks, const std::string& why,
                const std::string& consequence) {
    g_lost = true;
    std::fprintf(stderr, "%s: failure: MPI: lost %s (%s); %s\n", g_program.c_str(),
                 rank_list(w, ranks).c_str(), why.c_str(), consequence.c_str());
    std::fflush(stderr);
}

// Buffers and requests that MPI may still use after rank 0 gave up on a batch: kept for good.
std::mutex g_graveyard_mutex;
std::vector<std::shared_ptr<void>> g_graveyard;
void keep_forever(std::shared_ptr<void> p) {
    std::lock_guard lock(g_graveyard_mutex);
    g_graveyard.push_back(std::move(p));
}

// Liveness: rank 0 holds one TCP connection to every other rank, opened at start-up and never
// used. When a rank's process dies, its kernel closes the connection and rank 0 sees it at once,
// without asking MPI (which may be stuck on the same failure); when its host vanishes without a
// word, TCP keepalive notices in about 5 s. A rank rank 0 cannot reach this way (a firewall
// between the hosts on other ports) has no such connection: then only the grace after the stop
// signal and the stall time apply to it.
constexpr int kMaxAddresses = 8;
struct Contact {
    std::uint32_t port = 0;
    std::uint32_t addresses[kMaxAddresses] = {};  // IPv4, network byte order; 0: none
};
std::vector<int> g_live_fds;  // rank 0: per rank, -1 if none
int g_live_own = -1;          // ranks > 0: the accepted connection, kept open until exit

// This host's IPv4 addresses, loopback last.
std::vector<std::uint32_t> own_addresses() {
    std::vector<std::uint32_t> out, loop;
    ifaddrs* list = nullptr;
    if (getifaddrs(&list) != 0) return out;
    for (ifaddrs* a = list; a; a = a->ifa_next)
        if (a->ifa_addr && a->ifa_addr->sa_family == AF_INET) {
            const auto ip = reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr.s_addr;
            (ntohl(ip) >> 24 == 127 ? loop : out).push_back(ip);
        }
    freeifaddrs(list);
    out.insert(out.end(), loop.begin(), loop.end());
    return out;
}

int connect_within(std::uint32_t ip, std::uint16_t port, int timeout_ms) {
    const int fd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) return -1;
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(port);
    to.sin_addr.s_addr = ip;
    if (connect(fd, reinterpret_cast<const sockaddr*>(&to), sizeof to) != 0 &&
        errno != EINPROGRESS) {
        close(fd);
        return -1;
    }
    pollfd p{fd, POLLOUT, 0};
    int err = 0;
    socklen_t len = sizeof err;
    if (poll(&p, 1, timeout_ms) != 1 || getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) != 0 ||
        err != 0) {
        close(fd);
        return -1;
    }
    const int on = 1, idle = 2, interval = 1, count = 3;
    setsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &on, sizeof on);
    setsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle, sizeof idle);
    setsockopt(fd, IPPROTO_TCP, TCP_KEEPINTVL, &interval, sizeof interval);
    setsockopt(fd, IPPROTO_TCP, TCP_KEEPCNT, &count, sizeof count);
    return fd;
}

// Collective, on the MPI thread, right after MPI_Init. Rank 0 connects to each rank's listening
// socket and sends a token it makes up (random, broadcast over MPI afterwards); a rank keeps the
// connection that brings the token, so a stranger connecting first cannot take its place.
void open_liveness(const World& w) {
    Contact mine;
    int listener = -1;
    if (!w.root()) {
        listener = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_in any{};
        any.sin_family = AF_INET;
        any.sin_addr.s_addr = htonl(INADDR_ANY);
        socklen_t len = sizeof any;
        if (listener >= 0 &&
            (bind(listener, reinterpret_cast<sockaddr*>(&any), sizeof any) != 0 ||
             listen(listener, 8) != 0 ||
             getsockname(listener, reinterpret_cast<sockaddr*>(&any), &len) != 0)) {
            close(listener);
            listener = -1;
        }
        if (listener >= 0) {
            mine.port = ntohs(any.sin_port);
            const auto ips = own_addresses();
            for (std::size_t k = 0; k < ips.size() && k < kMaxAddresses; ++k)
                mine.addresses[k] = ips[k];
        }
    }
    std::vector<Contact> all(static_cast<std::size_t>(w.size));
    if (MPI_Gather(&mine, sizeof mine, MPI_BYTE, all.data(), sizeof mine, MPI_BYTE, 0,
                   MPI_COMM_WORLD) != MPI_SUCCESS)
        return;
    std::vector<std::uint64_t> reached(static_cast<std::size_t>(w.size) + 1, 0);  // + token
    if (w.root()) {
        std::random_device random;
        reached.back() = (std::uint64_t{random()} << 32) ^ random();
        g_live_fds.assign(static_cast<std::size_t>(w.size), -1);
        for (int r = 1; r < w.size; ++r) {
            const Contact& c = all[static_cast<std::size_t>(r)];
            for (int k = 0; c.port && k < kMaxAddresses && c.addresses[k]; ++k) {
                const int fd =
                    connect_within(c.addresses[k], static_cast<std::uint16_t>(c.port), 1000);
                if (fd < 0) continue;
                if (send(fd, &reached.back(), sizeof(std::uint64_t), MSG_NOSIGNAL) !=
                    static_cast<ssize_t>(sizeof(std::uint64_t))) {
                    close(fd);
                    continue;
                }
                g_live_fds[static_cast<std::size_t>(r)] = fd;
                reached[static_cast<std::size_t>(r)] = 1;
                break;
            }
        }
    }
    MPI_Bcast(reached.data(), w.size + 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    if (listener >= 0) {
        const double until = now_s() + 5.0;
        while (reached[static_cast<std::size_t>(w.rank)] && g_live_own < 0 && now_s() < until) {
            pollfd p{listener, POLLIN, 0};
            if (poll(&p, 1, 100) != 1) continue;
            const int fd = accept4(listener, nullptr, nullptr, SOCK_CLOEXEC);
            if (fd < 0) continue;
            timeval tv{1, 0};
            setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
            std::uint64_t token = 0;
            if (recv(fd, &token, sizeof token, MSG_WAITALL) == static_cast<ssize_t>(sizeof token) &&
                token == reached.back())
                g_live_own = fd;
            else
                close(fd);
        }
        close(listener);
    }
}

// Of `ranks`, those whose liveness connection has closed or failed.
std::vector<int> dead_ranks(const std::vector<int>& ranks) {
    std::vector<int> dead;
    for (int r : ranks) {
        const auto i = static_cast<std::size_t>(r);
        if (i >= g_live_fds.size() || g_live_fds[i] < 0) continue;
        pollfd p{g_live_fds[i], POLLIN | POLLRDHUP, 0};
        if (poll(&p, 1, 0) != 1) continue;
        char c;
        if ((p.revents & (POLLERR | POLLHUP | POLLRDHUP)) ||
            recv(g_live_fds[i], &c, 1, MSG_PEEK | MSG_DONTWAIT) == 0)
            dead.push_back(r);
    }
    return dead;
}

// Rank 0, when an MPI call did not return within the grace after the stop signal: one line,
// naming the ranks known dead if any.
void report_stuck(const char* what, const char* consequence) {
    std::vector<int> others;
    for (int r = 1; r < g_world.size; ++r) others.push_back(r);
    const auto dead = dead_ranks(others);
    if (!dead.empty()) {
        print_lost(g_world, dead, "its connection closed: the process or its host is gone",
                   fmt::format("{} did not return within {:.2f} s of the stop signal; {}", what,
                               kGraceS, consequence));
        return;
    }
    g_lost = true;
    std::fprintf(stderr,
                 "%s: failure: MPI: %s did not return within %.2f s of the stop signal (a rank or "
                 "its host is lost?); %s\n",
                 g_program.c_str(), what, kGraceS, consequence);
    std::fflush(stderr);
}

}  // namespace

World init(int* argc, char*** argv) {
    if (!launched_by_mpi()) return {};
    g_mpi = new MpiThread;
    World w;
    bool ok = false;
    g_mpi->call([&] {
        int initialised = 0;
        MPI_Initialized(&initialised);
        if (!initialised) {
            int provided = 0;
            // Only the MPI thread calls MPI.
            if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) return;
            g_initialised_here = true;
            // Errors come back as codes (and become exceptions) instead of killing the job.
            MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
        }
        MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
        MPI_Comm_size(MPI_COMM_WORLD, &w.size);
        // Every rank's host name, for the messages that name a lost rank.
        char name[MPI_MAX_PROCESSOR_NAME] = {};
        int len = 0;
        MPI_Get_processor_name(name, &len);
        std::vector<char> all(static_cast<std::size_t>(w.size) * MPI_MAX_PROCESSOR_NAME);
        if (MPI_Allgather(name, MPI_MAX_PROCESSOR_NAME, MPI_CHAR, all.data(),
                          MPI_MAX_PROCESSOR_NAME, MPI_CHAR, MPI_COMM_WORLD) == MPI_SUCCESS)
            for (int r = 0; r < w.size; ++r) {
                const char* p = all.data() + static_cast<std::size_t>(r) * MPI_MAX_PROCESSOR_NAME;
                w.hosts.emplace_back(p, strnlen(p, MPI_MAX_PROCESSOR_NAME));
            }
        if (w.size > 1) open_liveness(w);
        g_world = w;
        ok = true;
    });
    return ok ? w : World{};
}

int finalize(int exit_code) {
    if (g_lost) {
        // MPI_Finalize would wait for the lost rank; mpirun is ending the job anyway.
        std::fflush(nullptr);
        std::_Exit(kExitFailure);
    }
    if (!g_mpi) return exit_code;
    // After a stop signal, MPI_Finalize gets the grace: it waits for every rank, a lost one too.
    if (!call_until_stopped([] {
            int finalised = 0;
            MPI_Finalized(&finalised);
            if (g_initialised_here && !finalised) MPI_Finalize();
        })) {
        // mpirun, ending the job after Ctrl-C or a lost rank, does not let MPI_Finalize finish.
        // The output is written; a dead rank is named, Ctrl-C needs no word.
        std::vector<int> others;
        for (int r = 1; g_world.root() && r < g_world.size; ++r) others.push_back(r);
        const auto dead = dead_ranks(others);
        if (!dead.empty())
            print_lost(g_world, dead, "its connection closed: the process or its host is gone",
                       "the output above is complete");
        std::fflush(nullptr);
        std::_Exit(dead.empty() ? exit_code : kExitFailure);
    }
    g_mpi->quit();
    return exit_code;
}

int Phases::setup_done() {
    if (!world_.distributed() || phase_ != Phase::setup) return 0;
    // Two reductions: the lowest failing rank (size if none), then that rank's exit code.
    int lowest = world_.size, code = 0;
    g_mpi->call([&] {
        int mine = world_.size;
        MPI_Allreduce(&mine, &lowest, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
        if (lowest != world_.size) MPI_Bcast(&code, 1, MPI_INT, lowest, MPI_COMM_WORLD);
    });
    phase_ = lowest == world_.size ? Phase::running : Phase::done;
    return code;
}

void Phases::report(int exit_code, const std::string& line) {
    switch (phase_) {
        case Phase::setup: {
            // The other ranks are in setup_done() or here: meet them there.
            int lowest = world_.size, code = exit_code;
            g_mpi->call([&] {
                int mine = world_.rank;
                MPI_Allreduce(&mine, &lowest, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
                MPI_Bcast(&code, 1, MPI_INT, lowest, MPI_COMM_WORLD);
            });
            phase_ = Phase::done;
            if (lowest == world_.rank) std::fprintf(stderr, "%s\n", line.c_str());
            return;
        }
        case Phase::running: {
            std::fprintf(stderr, "%s (rank %d of %d; ending the MPI job)\n", line.c_str(),
                         world_.rank, world_.size);
            std::fflush(nullptr);
            const int code = exit_code == 0 ? 1 : exit_code;
            // MPI_Abort does not return; if the MPI thread is stuck (or a rank is already lost
            // and mpirun is ending the job), end this process alone.
            if (!g_lost) (void)g_mpi->call_for([code] { MPI_Abort(MPI_COMM_WORLD, code); }, 5.0);
            std::_Exit(code);
        }
        case Phase::done:
            std::fprintf(stderr, "%s\n", line.c_str());
            return;
    }
}

Phases::Phases(const World& world, std::string program)
    : world_(world), program_(std::move(program)) {
    g_program = program_;
    if (world_.distributed())
        set_error_reporter([this](int code, const std::string& line) { report(code, line); });
}

Phases::~Phases() {
    if (world_.distributed()) set_error_reporter({});
}

// ---------------------------------------------------------------------------------------------
// tuner: batches

DistributedEvaluator::DistributedEvaluator(CostEngine& engine, const World& world,
                                           const std::atomic<bool>* stop)
    : engine_(engine), world_(world), stop_(stop) {
    if (stop) g_stop = stop;
}

std::vector<double> DistributedEvaluator::evaluate_jobs(std::span<const double> gains,
                                                        std::size_t count, std::size_t begin,
                                                        std::size_t end) {
    const auto per_plant = engine_.evaluate_plant_jobs(gains, count, begin, end);
    // A diverged plant travels as NaN: a real per-plant cost is never NaN (docs/model.md §6 makes a
    // non-finite step a divergence).
    std::vector<double> out(per_plant.size());
    for (std::size_t k = 0; k < out.size(); ++k)
        out[k] = per_plant[k] ? *per_plant[k] : std::numeric_limits<double>::quiet_NaN();
    return out;
}

namespace {

// One batch of rank 0 in flight: what the MPI thread and rank 0's main thread share.
struct BatchState {
    std::mutex mutex;
    std::condition_variable changed;
    std::vector<double> out;              // the batch message
    std::vector<std::vector<double>> in;  // each rank's share, as received
    std::vector<MPI_Request> requests;    // sends (ranks 1..N-1), then receives
    std::vector<char> arrived;            // per rank
    bool sent = false;                    // MPI thread: the receives and sends are posted
    bool poll = false;                    // main: rank 0's own share is done, wait now
    bool give_up = false;                 // main: stop polling, never touch this again
    bool complete = false;                // MPI thread: every request is done
    std::exception_ptr error;
};

}  // namespace

void DistributedEvaluator::evaluate(std::span<const double> gains, std::span<double> costs) {
    if (!world_.distributed() || g_lost) {
        engine_.evaluate(gains, costs);
        return;
    }
    const std::size_t count = costs.size();
    if (gains.size() != count * engine_.dimension())
        throw std::invalid_argument("DistributedEvaluator: gains and costs disagree in size");
    const auto size = static_cast<std::size_t>(world_.size);
    const std::size_t jobs = count * engine_.plants();
    const double latency = emulated_latency_s();
    const std::uint64_t batch = ++batches_;

    // Out: the same batch to every rank (sent one after the other; on a real network they are
    // in flight together). In: each rank's share, received as it comes.
    auto st = std::make_shared<BatchState>();
    st->out.assign(kBatchHead, 0);
    st->out[0] = kEvaluate;
    st->out[1] = static_cast<double>(count);
    st->out[2] = static_cast<double>(batch);
    st->out.insert(st->out.end(), gains.begin(), gains.end());
    st->in.resize(size);
    for (std::size_t r = 1; r < size; ++r) {
        const auto [b, e] = share_of(jobs, static_cast<int>(r), world_.size);
        st->in[r].assign(kShareHead + (e - b), 0);
    }
    st->requests.assign(2 * (size - 1), MPI_REQUEST_NULL);
    st->arrived.assign(size, 0);
    g_mpi->post([st, size] {
        try {
            for (std::size_t r = 1; r < size; ++r)
                check(MPI_Irecv(st->in[r].data(), to_int(st->in[r].size(), "a share"), MPI_DOUBLE,
                                static_cast<int>(r), kTagShare, MPI_COMM_WORLD,
                                &st->requests[size - 1 + r - 1]),
                      "receive of a share");
            st->out[3] = now_s();
            for (std::size_t r = 1; r < size; ++r)
                check(
                    MPI_Isend(st->out.data(), to_int(st->out.size(), "a batch"), MPI_DOUBLE,
                              static_cast<int>(r), kTagBatch, MPI_COMM_WORLD, &st->requests[r - 1]),
                    "send of a batch");
            {
                // Nothing to do while rank 0 does its own share.
                std::unique_lock lock(st->mutex);
                st->sent = true;
                st->changed.notify_all();
                st->changed.wait(lock, [&] { return st->poll || st->give_up; });
            }
            // Spin for the first 2 ms (rank 0's main thread sleeps meanwhile), then yield.
            const double polling_since = now_s();
            std::vector<int> indices(st->requests.size());
            for (;;) {
                int n = 0;
                check(MPI_Testsome(static_cast<int>(st->requests.size()), st->requests.data(), &n,
                                   indices.data(), MPI_STATUSES_IGNORE),
                      "wait for the shares");
                std::lock_guard lock(st->mutex);
                if (st->give_up) {
                    keep_forever(st);  // MPI may still write to its buffers
                    return;
                }
                for (int k = 0; k < n && n != MPI_UNDEFINED; ++k) {
                    const auto i = static_cast<std::size_t>(indices[static_cast<std::size_t>(k)]);
                    if (i >= size - 1) st->arrived[i - (size - 1) + 1] = 1;
                }
                bool all = true;
                for (const auto& q : st->requests) all = all && q == MPI_REQUEST_NULL;
                if (all) {
                    st->complete = true;
                    st->changed.notify_all();
                    return;
                }
                if (n > 0) st->changed.notify_all();
                if ((n == 0 || n == MPI_UNDEFINED) && now_s() - polling_since > 2e-3) short_sleep();
            }
        } catch (...) {
            std::lock_guard lock(st->mutex);
            st->error = std::current_exception();
            st->changed.notify_all();
            keep_forever(st);
        }
    });

    // Rank 0's main thread waits for the MPI thread with a deadline: after a lost peer the MPI
    // thread may never come back. A rank is lost when its liveness connection closed; when it
    // has not answered within the grace after SIGINT/SIGTERM (a live rank answers within about
    // its share's time); or when it has been silent for the stall time without a signal.
    double signal_at = -1, own = 0, own_end = now_s();
    std::string why;
    std::vector<int> missing, dead;
    std::unique_lock lock(st->mutex);
    auto wait = [&](auto ready) {
        const double grace = std::min(0.75, kGraceS + 2 * own),
                     stall = std::max(stall_s(), 20 * own);
        for (;;) {
            if (st->error) std::rethrow_exception(st->error);
            if (ready()) return true;
            const double t = now_s();
            std::vector<int> waiting_for;
            for (std::size_t r = 1; r < size; ++r)
                if (!st->arrived[r]) waiting_for.push_back(static_cast<int>(r));
            dead = dead_ranks(waiting_for);
            if (stop_ && stop_->load() && signal_at < 0) signal_at = t;
            if (!dead.empty())
                why = fmt::format(
                    "its connection closed: the process or its host is gone; "
                    "batch {}",
                    batch);
            else if (signal_at >= 0 && t - signal_at > grace)
                why = fmt::format("no answer to batch {} within {:.2f} s of the stop signal", batch,
                                  grace);
            else if (t - own_end > stall)
                why = fmt::format("no answer to batch {} for {:.0f} s", batch, stall);
            if (!why.empty()) {
                // After a lost peer the MPI library may deliver nothing more: rank 0 does every
                // share that has not arrived.
                st->give_up = true;
                missing = waiting_for;
                return false;
            }
            st->changed.wait_for(lock, std::chrono::milliseconds(1));
        }
    };
    // The batch goes out before rank 0 starts on its own share (the MPI thread may share its
    // core, and would otherwise wait for it).
    std::vector<std::vector<double>> shares(size);
    if (wait([&] { return st->sent; })) {
        lock.unlock();
        const double own_start = now_s();
        const auto [b0, e0] = share_of(jobs, 0, world_.size);
        try {
            shares[0] = evaluate_jobs(gains, count, b0, e0);
        } catch (const BatchCancelled&) {
            // SIGINT/SIGTERM stopped rank 0's share: the batch is abandoned. The MPI thread
            // stops polling and keeps the batch's buffers (the shares may still arrive); the
            // other ranks go on to the stop message.
            lock.lock();
            st->give_up = true;
            st->changed.notify_all();
            throw;
        }
        own_end = now_s();
        own = own_end - own_start;
        lock.lock();
        st->poll = true;
        st->changed.notify_all();
        wait([&] { return st->complete; });
    }
    double ready_at = 0;  // a share counts from its send time + the emulated latency
    for (std::size_t r = 1; r < size; ++r)
        if (st->arrived[r]) {
            shares[r].assign(st->in[r].begin() + kShareHead, st->in[r].end());
            ready_at = std::max(ready_at, st->in[r][1] + latency);
        }
    lock.unlock();
    if (latency > 0) wait_until(ready_at);
    if (shares[0].empty() && jobs > 0) {
        const auto [b0, e0] = share_of(jobs, 0, world_.size);
        shares[0] = evaluate_jobs(gains, count, b0, e0);
    }
    if (!missing.empty()) {
        // Rank 0 does the missing shares itself: the batch's costs are the same bits. It names
        // the ranks known dead, else every rank that did not answer.
        print_lost(world_, dead.empty() ? missing : dead, why,
                   signal_at >= 0
                       ? "rank 0 stops there (the batch in flight is abandoned, as on Ctrl-C)"
                       : "rank 0 goes on alone");
        for (int r : missing) {
            const auto [b, e] = share_of(jobs, r, world_.size);
            shares[static_cast<std::size_t>(r)] = evaluate_jobs(gains, count, b, e);
        }
    } else if (!why.empty()) {
        // Every share had arrived; only the sends had not completed (or the latency not passed).
        g_lost = true;
        std::fprintf(stderr, "%s: failure: MPI: %s; the batch was complete, rank 0 stops there\n",
                     g_program.c_str(), why.c_str());
    }

    std::vector<std::optional<double>> per_plant(jobs);
    std::size_t k = 0;
    for (const auto& share : shares)
        for (double c : share) {
            if (!std::isnan(c)) per_plant[k] = c;
            ++k;
        }
    CostEngine::penalise(engine_.finish_batch(per_plant, count), costs);
}

void DistributedEvaluator::serve() {
    // The whole loop runs on the MPI thread: a serving rank has nothing else to do.
    g_mpi->call([this] {
        const double latency = emulated_latency_s();
        std::vector<double> in, out;
        for (;;) {
            MPI_Status status;
            check(MPI_Probe(0, kTagBatch, MPI_COMM_WORLD, &status), "wait for a batch");
            int n = 0;
            check(MPI_Get_count(&status, MPI_DOUBLE, &n), "size of a batch");
            in.resize(static_cast<std::size_t>(std::max(n, 0)));
            check(
                MPI_Recv(in.data(), n, MPI_DOUBLE, 0, kTagBatch, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
                "receive of a batch");
            if (in.size() < kBatchHead)
                throw std::runtime_error("MPI: a batch message is truncated");
            if (in[0] == kStop) return;
            const auto count = static_cast<std::size_t>(in[1]);
            if (in.size() != kBatchHead + count * engine_.dimension())
                throw std::runtime_error("MPI: a batch message has the wrong size");
            if (latency > 0) wait_until(in[3] + latency);
            if (fault_injected(world_, "batch"))
                throw std::runtime_error(
                    "injected fault (TUNER_MPI_FAULT) while evaluating a batch");
            const auto [b, e] = share_of(count * engine_.plants(), world_.rank, world_.size);
            const std::span<const double> gains(in.data() + kBatchHead, in.size() - kBatchHead);
            const std::vector<double> mine = evaluate_jobs(gains, count, b, e);
            out.assign({in[2], now_s()});
            out.insert(out.end(), mine.begin(), mine.end());
            check(MPI_Send(out.data(), to_int(out.size(), "a share"), MPI_DOUBLE, 0, kTagShare,
                           MPI_COMM_WORLD),
                  "send of a share");
        }
    });
}

void DistributedEvaluator::stop() {
    if (!world_.distributed() || stopped_ || g_lost) return;
    stopped_ = true;
    const int size = world_.size;
    if (!call_until_stopped([size] {
            const double message[kBatchHead] = {kStop, 0, 0, now_s()};
            for (int r = 1; r < size; ++r)
                check(MPI_Send(message, static_cast<int>(kBatchHead), MPI_DOUBLE, r, kTagBatch,
                               MPI_COMM_WORLD),
                      "send of stop");
        }))
        report_stuck("releasing the other ranks", "rank 0 stops with what it has");
}

// ---------------------------------------------------------------------------------------------
// compare: run records

struct RunExchange::State {
    std::mutex mutex;
    std::condition_variable changed;
    // ranks > 0: index + packed record, to send; the run loop's end; the MPI thread's end
    std::deque<std::string> outbox;
    bool runs_done = false, sender_done = false;
    // rank 0: packed records by run index; when each rank was last heard from; stop receiving
    std::map<std::size_t, std::string> inbox;
    std::vector<std::size_t> received;
    std::vector<double> heard;
    std::vector<char> gone;   // declared lost: nothing more is taken from it
    std::uint64_t polls = 0;  // the receiver's loop count (it stops when MPI blocks)
    bool stop_receiving = false, receiver_done = false;
    std::exception_ptr error;
    std::vector<std::string> lost_ranks;
};

RunExchange::RunExchange(const World& world, const std::atomic<bool>* stop, std::size_t total_runs)
    : world_(world), stop_(stop), total_runs_(total_runs), state_(std::make_shared<State>()) {
    if (stop) g_stop = stop;
}

RunExchange::~RunExchange() = default;

RunSharing RunExchange::sharing() {
    RunSharing s;
    const World w = world_;
    s.owns = [w](std::size_t i) { return owns_run(w, i); };
    std::shared_ptr<State> st = state_;
    if (!w.root()) {
        s.finished = [st](std::size_t i, const RunRecord& rec) {
            const std::uint64_t index = i;
            std::string bytes(reinterpret_cast<const char*>(&index), sizeof index);
            bytes += pack_record(rec);
            std::lock_guard lock(st->mutex);
            st->outbox.push_back(std::move(bytes));
            st->changed.notify_all();
        };
        return s;
    }
    // Rank 0, once its own runs are done: wait for the others' records, declaring a rank lost
    // when it is silent a grace after the stop signal or for the stall time.
    const std::size_t total = total_runs_;
    const std::atomic<bool>* stop = stop_;
    s.gather = [st, w, total, stop](std::vector<RunRecord>& runs) {
        const auto size = static_cast<std::size_t>(w.size);
        std::vector<std::size_t> expected(size, 0);
        for (std::size_t i = 0; i < total; ++i) ++expected[i % size];
        const double stall = stall_s();
        double signal_at = -1, dead_at = -1, polled_at = now_s();
        std::unique_lock lock(st->mutex);
        std::uint64_t polls_seen = st->polls;
        auto& gone = st->gone;
        for (;;) {
            if (st->error) std::rethrow_exception(st->error);
            bool all_in = true;
            for (std::size_t r = 1; r < size; ++r)
                all_in = all_in && (gone[r] || st->received[r] == expected[r]);
            if (all_in) break;
            const double t = now_s();
            if (stop && stop->load() && signal_at < 0) signal_at = t;
            if (st->polls != polls_seen) {
                polls_seen = st->polls;
                polled_at = t;
            }
            // A rank is lost when its connection closed (known dead); when it stays silent a
            // grace after the stop signal or for the stall time; or, once a rank is dead and
            // rank 0's MPI thread has stopped polling (OpenMPI can block on a lost peer), when
            // it has not delivered by a grace later: nothing more can arrive then.
            std::vector<int> waiting_for, dead_now, silent;
            for (std::size_t r = 1; r < size; ++r)
                if (!gone[r] && st->received[r] != expected[r])
                    waiting_for.push_back(static_cast<int>(r));
            for (int r : dead_ranks(waiting_for)) {
                dead_now.push_back(r);
                if (dead_at < 0) dead_at = t;
            }
            const bool mpi_stuck = dead_at >= 0 && t - polled_at > 0.1 && t - dead_at > kGraceS;
            for (int r : waiting_for) {
                if (std::find(dead_now.begin(), dead_now.end(), r) != dead_now.end()) continue;
                const double heard = st->heard[static_cast<std::size_t>(r)];
                if ((signal_at >= 0 && heard < signal_at && t - signal_at > kGraceS) ||
                    t - heard > stall || mpi_stuck)
                    silent.push_back(r);
            }
            // One line for the lot: a dead rank waits up to a grace for the others' fate.
            const bool others_pending = dead_now.size() + silent.size() < waiting_for.size();
            if (!dead_now.empty() && others_pending && t - dead_at <= kGraceS) dead_now.clear();
            if (!dead_now.empty() || !silent.empty()) {
                std::size_t unsent = 0;
                std::vector<int> lost = dead_now;
                lost.insert(lost.end(), silent.begin(), silent.end());
                std::vector<std::string> whys;
                for (int r : lost) {
                    gone[static_cast<std::size_t>(r)] = 1;
                    st->lost_ranks.push_back(fmt::format("rank {} on {}", r, w.host(r)));
                    for (std::size_t i = static_cast<std::size_t>(r); i < total; i += size)
                        if (!st->inbox.count(i)) {
                            runs.at(i).status = RunStatus::lost;
                            runs.at(i).result = {};
                            ++unsent;
                        }
                }
                if (!dead_now.empty())
                    whys.push_back(
                        fmt::format("{} (its connection closed: the process or its host is gone)",
                                    rank_list(w, dead_now)));
                if (!silent.empty())
                    whys.push_back(fmt::format(
                        "{} ({})", rank_list(w, silent),
                        mpi_stuck ? std::string("nothing more could arrive after that")
                        : signal_at >= 0
                            ? fmt::format("no message within {:.2f} s of the stop signal", kGraceS)
                            : fmt::format("no message for {:.0f} s", stall)));
                g_lost = true;
                std::fprintf(stderr,
                             "%s: failure: MPI: lost %s; %zu unsent run(s) are marked "
                             "lost in the report\n",
                             g_program.c_str(), fmt::format("{}", fmt::join(whys, ", ")).c_str(),
                             unsent);
                std::fflush(stderr);
            }
            st->changed.wait_for(lock, std::chrono::milliseconds(2));
        }
        st->stop_receiving = true;
        st->changed.notify_all();
        // Every record received, a lost rank's included (those came before it was lost).
        for (const auto& [i, bytes] : st->inbox) unpack_record(bytes, runs.at(i));
    };
    return s;
}

SuiteRun RunExchange::run(const std::function<SuiteRun()>& suite_run) {
    std::shared_ptr<State> st = state_;
    const auto size = static_cast<std::size_t>(world_.size);
    const World w = world_;
    const std::size_t total = total_runs_;
    const std::atomic<bool>* stop = stop_;
    if (!w.root()) {
        // The MPI thread sends each record as its run ends, a heartbeat every second while runs
        // are left, and one at once when SIGINT/SIGTERM arrives (so rank 0 can tell this rank
        // from a lost one).
        std::size_t mine = 0;
        for (std::size_t i = 0; i < total; ++i) mine += owns_run(w, i);
        g_mpi->post([st, stop, mine] {
            try {
                bool told_stop = false;
                double last_sent = now_s();
                std::size_t sent = 0;
                const char beat = 0;
                for (;;) {
                    std::deque<std::string> todo;
                    bool done = false;
                    {
                        std::unique_lock lock(st->mutex);
                        st->changed.wait_for(lock, std::chrono::milliseconds(10),
                                             [&] { return !st->outbox.empty() || st->runs_done; });
                        todo.swap(st->outbox);
                        done = st->runs_done;
                    }
                    for (const auto& bytes : todo) {
                        check(MPI_Send(bytes.data(), to_int(bytes.size(), "a run record"), MPI_BYTE,
                                       0, kTagRecord, MPI_COMM_WORLD),
                              "send of a run record");
                        last_sent = now_s();
                        ++sent;
                    }
                    if (done || sent >= mine) break;
                    const bool stopping = stop && stop->load();
                    if ((stopping && !told_stop) || now_s() - last_sent > 1.0) {
                        told_stop = told_stop || stopping;
                        check(MPI_Send(&beat, 1, MPI_BYTE, 0, kTagBeat, MPI_COMM_WORLD),
                              "send of a heartbeat");
                        last_sent = now_s();
                    }
                }
            } catch (...) {
                std::lock_guard lock(st->mutex);
                st->error = std::current_exception();
            }
            std::lock_guard lock(st->mutex);
            st->sender_done = true;
            st->changed.notify_all();
        });
        SuiteRun result = suite_run();
        std::unique_lock lock(st->mutex);
        st->runs_done = true;
        st->changed.notify_all();
        st->changed.wait(lock, [&] { return st->sender_done; });
        if (st->error) std::rethrow_exception(st->error);
        return result;
    }

    // Rank 0: the MPI thread receives the records into the inbox until gather has them all.
    st->received.assign(size, 0);
    st->heard.assign(size, now_s());
    st->gone.assign(size, 0);
    g_mpi->post([st, size, total] {
        try {
            std::vector<char> bytes;
            for (;;) {
                int flag = 0;
                MPI_Status status;
                check(MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status),
                      "wait for run records");
                if (!flag) {
                    std::unique_lock lock(st->mutex);
                    ++st->polls;
                    if (st->stop_receiving) break;
                    st->changed.wait_for(lock, std::chrono::milliseconds(1));
                    continue;
                }
                int n = 0;
                check(MPI_Get_count(&status, MPI_BYTE, &n), "size of a message");
                bytes.resize(static_cast<std::size_t>(std::max(n, 0)));
                check(MPI_Recv(bytes.data(), n, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG,
                               MPI_COMM_WORLD, MPI_STATUS_IGNORE),
                      "receive of a run record");
                const auto r = static_cast<std::size_t>(status.MPI_SOURCE);
                std::lock_guard lock(st->mutex);
                if (r >= size || st->gone[r]) continue;
                st->heard[r] = now_s();
                if (status.MPI_TAG == kTagRecord) {
                    std::uint64_t index = 0;
                    if (bytes.size() < sizeof index)
                        throw std::runtime_error("MPI: a run record is truncated");
                    std::memcpy(&index, bytes.data(), sizeof index);
                    if (index >= total || index % size != r)
                        throw std::runtime_error(fmt::format(
                            "MPI: rank {} sent run {}, which is not one of its runs", r, index));
                    st->inbox[index].assign(bytes.begin() + sizeof index, bytes.end());
                    ++st->received[r];
                }
                st->changed.notify_all();
            }
        } catch (...) {
            std::lock_guard lock(st->mutex);
            st->error = std::current_exception();
            st->changed.notify_all();
            return;
        }
        std::lock_guard lock(st->mutex);
        st->receiver_done = true;
        st->changed.notify_all();
    });
    SuiteRun result = suite_run();
    {
        std::unique_lock lock(st->mutex);
        st->stop_receiving = true;
        st->changed.notify_all();
        // Without a lost rank the receiver ends at once; with one it may be stuck inside MPI.
        if (!g_lost) st->changed.wait(lock, [&] { return st->receiver_done || st->error; });
        if (st->error) std::rethrow_exception(st->error);
        result.lost_ranks = st->lost_ranks;
    }
    return result;
}

#else  // one process: nothing to communicate

bool built_with_mpi() { return false; }
World init(int*, char***) { return {}; }
int finalize(int exit_code) { return exit_code; }
Phases::Phases(const World& world, std::string program)
    : world_(world), program_(std::move(program)) {}
Phases::~Phases() = default;
int Phases::setup_done() { return 0; }
void Phases::report(int, const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); }
DistributedEvaluator::DistributedEvaluator(CostEngine& engine, const World& world,
                                           const std::atomic<bool>* stop)
    : engine_(engine), world_(world), stop_(stop) {}
std::vector<double> DistributedEvaluator::evaluate_jobs(std::span<const double>, std::size_t,
                                                        std::size_t, std::size_t) {
    return {};
}
void DistributedEvaluator::evaluate(std::span<const double> gains, std::span<double> costs) {
    engine_.evaluate(gains, costs);
}
void DistributedEvaluator::serve() {}
void DistributedEvaluator::stop() {}
struct RunExchange::State {};
RunExchange::RunExchange(const World& world, const std::atomic<bool>* stop, std::size_t total_runs)
    : world_(world), stop_(stop), total_runs_(total_runs), state_(std::make_shared<State>()) {}
RunExchange::~RunExchange() = default;
RunSharing RunExchange::sharing() { return {}; }
SuiteRun RunExchange::run(const std::function<SuiteRun()>& suite_run) { return suite_run(); }

#endif

}  // namespace pendulum::app::mpi
