#pragma once
// Test harness for `tuner serve`: starts the server on a free loopback port (--port 0, the port
// read back from its stdout), talks to it with cpp-httplib, and always kills it at the end.
#include <fcntl.h>
#include <httplib.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "../e2e_support.hpp"  // e2e::scaled_timeout: every wait below is scaled under sanitizers

namespace serve_test {

// A bound for httplib's connection and read timeouts (whole seconds), scaled like the others.
inline time_t scaled_seconds(double seconds) {
    return static_cast<time_t>(std::ceil(e2e::scaled_timeout(seconds)));
}

inline std::string bin(const std::string& program) {
    return std::string(TUNER_BIN_DIR) + "/" + program;
}

inline std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

inline std::string make_temp_dir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "tuner-serve-XXXXXX").string();
    if (!::mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
    return pattern;
}

struct TempDir {
    std::string dir = make_temp_dir();
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
    std::string path(const std::string& name) const { return dir + "/" + name; }
};

// The port in the server's "listening on http://127.0.0.1:PORT" line, 0 while there is none.
// (No std::regex here: libcpp-httplib's own regexes would then run the test binary's TSan-
// instrumented copies of libstdc++'s matcher templates on objects the uninstrumented library
// built, and scripts/sanitize.sh's TSan pass would report that as a race.)
inline int listening_port(const std::string& out) {
    const std::string prefix = "listening on http://127.0.0.1:";
    const auto at = out.find(prefix);
    if (at == std::string::npos) return 0;
    int port = 0;
    std::size_t i = at + prefix.size(), digits = 0;
    for (; i < out.size() && out[i] >= '0' && out[i] <= '9' && digits < 6; ++i, ++digits)
        port = port * 10 + (out[i] - '0');
    // a whole number followed by the end of the line (not a line still being written)
    return digits > 0 && i < out.size() &&
                   (out[i] == '\n' || out[i] == '\r' || out[i] == ' ' || out[i] == '/')
               ? port
               : 0;
}

// A running `tuner serve`; the destructor kills it (SIGKILL) if it still runs.
class Server {
  public:
    // file_size_limit ≥ 0: the server runs with RLIMIT_FSIZE at that many bytes (SIGXFSZ
    // ignored), so that a write beyond it fails as on a full disk (raise it with prlimit).
    Server(const std::string& log_dir, const std::vector<std::string>& args,
           const std::string& tag = "serve", long long file_size_limit = -1) {
        out_path_ = log_dir + "/" + tag + ".out";
        err_path_ = log_dir + "/" + tag + ".err";
        std::vector<std::string> argv_s = {bin("tuner"), "serve",       "--port",
                                           "0",          "--log-level", "warn"};
        argv_s.insert(argv_s.end(), args.begin(), args.end());
        std::vector<char*> argv;
        for (auto& a : argv_s) argv.push_back(a.data());
        argv.push_back(nullptr);
        pid_ = ::fork();
        if (pid_ < 0) throw std::runtime_error("fork failed");
        if (pid_ == 0) {
            sigset_t none;
            sigemptyset(&none);
            ::sigprocmask(SIG_SETMASK, &none, nullptr);
            const int in = ::open("/dev/null", O_RDONLY);
            const int out = ::open(out_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            const int err = ::open(err_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            ::dup2(in, 0);
            ::dup2(out, 1);
            ::dup2(err, 2);
            if (file_size_limit >= 0) {
                ::signal(SIGXFSZ, SIG_IGN);  // kept across exec: a write fails with EFBIG
                const rlimit rl{static_cast<rlim_t>(file_size_limit), RLIM_INFINITY};
                ::setrlimit(RLIMIT_FSIZE, &rl);
            }
            ::execv(argv[0], argv.data());
            ::_exit(127);
        }
        const auto deadline = std::chrono::steady_clock::now() +
                              std::chrono::duration<double>(e2e::scaled_timeout(10));
        while (port_ == 0 && std::chrono::steady_clock::now() < deadline) {
            port_ = listening_port(slurp(out_path_));
            if (port_ != 0) break;
            if (!running()) break;
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        if (port_ == 0) {
            kill9();
            throw std::runtime_error("tuner serve did not start: " + slurp(err_path_));
        }
    }
    ~Server() { kill9(); }
    Server(const Server&) = delete;
    Server& operator=(const Server&) = delete;

    int port() const { return port_; }
    int pid() const { return pid_; }
    std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
    std::string stderr_text() const { return slurp(err_path_); }
    std::string stdout_text() const { return slurp(out_path_); }

    bool running() {
        if (pid_ <= 0) return false;
        int status = 0;
        if (::waitpid(pid_, &status, WNOHANG) == pid_) {
            exit_status_ = status;
            pid_ = -1;
            return false;
        }
        return true;
    }
    void kill9() {
        if (pid_ > 0) {
            ::kill(pid_, SIGKILL);
            int status = 0;
            ::waitpid(pid_, &status, 0);
            exit_status_ = status;
            pid_ = -1;
        }
    }
    // SIGTERM and wait (≤ scaled timeout); returns the exit code (or 128 + signal), −1 on timeout
    // (then killed).
    int stop(double timeout_s = 20) {
        if (pid_ <= 0) return exit_code();
        ::kill(pid_, SIGTERM);
        const auto deadline = std::chrono::steady_clock::now() +
                              std::chrono::duration<double>(e2e::scaled_timeout(timeout_s));
        while (running()) {
            if (std::chrono::steady_clock::now() > deadline) {
                kill9();
                return -1;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        return exit_code();
    }
    int exit_code() const {
        return WIFEXITED(exit_status_)
                   ? WEXITSTATUS(exit_status_)
                   : 128 + (WIFSIGNALED(exit_status_) ? WTERMSIG(exit_status_) : 0);
    }

  private:
    pid_t pid_ = -1;
    int port_ = 0;
    int exit_status_ = 0;
    std::string out_path_, err_path_;
};

// cpp-httplib (0.11) writes to sockets without MSG_NOSIGNAL: a write to a connection the
// server closed would raise SIGPIPE and kill the test binary instead of failing one request.
inline const bool sigpipe_ignored = [] {
    ::signal(SIGPIPE, SIG_IGN);
    return true;
}();

// A small JSON client for one server.
class Client {
  public:
    explicit Client(int port, std::string token = {})
        : c_("127.0.0.1", port), token_(std::move(token)) {
        c_.set_connection_timeout(scaled_seconds(5));
        c_.set_read_timeout(scaled_seconds(30));
        c_.set_keep_alive(true);
        c_.set_tcp_nodelay(true);
    }
    httplib::Headers headers(const std::string& accept = "application/json") const {
        httplib::Headers h{{"Accept", accept}};
        if (!token_.empty()) h.emplace("Authorization", "Bearer " + token_);
        return h;
    }
    struct Reply {
        int status = 0;
        std::string body;
        nlohmann::json json() const { return nlohmann::json::parse(body, nullptr, false); }
    };
    // A kept-alive connection that the server has just closed (idle timeout, keep-alive limit)
    // fails the next request's write; as HTTP clients do, such a request, which the server
    // cannot have seen whole, is sent once more on a new connection. Any other failure is
    // returned as status 0.
    Reply get(const std::string& path, const std::string& accept = "application/json") {
        auto r = c_.Get(path, headers(accept));
        if (!r && r.error() == httplib::Error::Write) r = c_.Get(path, headers(accept));
        return r ? Reply{r->status, r->body} : Reply{};
    }
    Reply post(const std::string& path, const std::string& body) {
        auto r = c_.Post(path, headers(), body, "application/json");
        if (!r && r.error() == httplib::Error::Write)
            r = c_.Post(path, headers(), body, "application/json");
        return r ? Reply{r->status, r->body} : Reply{};
    }
    Reply post(const std::string& path, const nlohmann::json& body) {
        return post(path, body.dump());
    }
    httplib::Client& raw() { return c_; }

    // Polls until the job has ended (≤ scaled timeout); returns its last JSON.
    nlohmann::json wait_job(std::int64_t id, double timeout_s = 60) {
        const auto deadline = std::chrono::steady_clock::now() +
                              std::chrono::duration<double>(e2e::scaled_timeout(timeout_s));
        nlohmann::json j;
        while (std::chrono::steady_clock::now() < deadline) {
            j = get("/v1/jobs/" + std::to_string(id)).json();
            const std::string s = j.is_object() ? j.value("status", "") : "";
            if (s != "queued" && s != "running" && !s.empty()) return j;
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        return j;
    }

  private:
    httplib::Client c_;
    std::string token_;
};

// Runs build/bin/tuner with args; returns its stdout (exit code in *rc).
inline std::string run_tuner(const std::vector<std::string>& args, int* rc = nullptr) {
    TempDir tmp;
    const std::string out = tmp.path("out"), err = tmp.path("err");
    std::vector<std::string> argv_s = {bin("tuner")};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
        const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ::dup2(o, 1);
        ::dup2(e, 2);
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (rc) *rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    return slurp(out) + (rc && *rc != 0 ? slurp(err) : std::string());
}

// The object `tuner --json` prints, without what differs between runs (wall time, history path).
inline nlohmann::json comparable(nlohmann::json j) {
    if (j.is_object()) {
        j.erase("wall_time_s");
        j.erase("history");
    }
    return j;
}

}  // namespace serve_test
