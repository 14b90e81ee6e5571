#include "e2e_support.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace e2e {

double timeout_scale() {
    static const double scale = [] {
        const char* text = std::getenv("TUNER_TEST_TIMEOUT_SCALE");
        if (!text || !*text) return 1.0;
        char* end = nullptr;
        const double x = std::strtod(text, &end);
        if (end == text || *end != '\0' || !std::isfinite(x) || x < 1 || x > 1000)
            throw std::runtime_error(
                std::string("TUNER_TEST_TIMEOUT_SCALE must be a number from 1 to 1000, not '") +
                text + "'");
        return x;
    }();
    return scale;
}

double scaled_timeout(double seconds) { return seconds * timeout_scale(); }

std::string describe(const Run& r) {
    return "exit " + std::to_string(r.exit_code) + "\n--- stdout ---\n" + r.out +
           "\n--- stderr ---\n" + r.err;
}

ScopedEnv::ScopedEnv(std::string name, const std::string& value) : name_(std::move(name)) {
    setenv(name_.c_str(), value.c_str(), 1);
}

ScopedEnv::~ScopedEnv() { unsetenv(name_.c_str()); }

std::string bin(const std::string& program) {
    if (!program.empty() && program[0] == '/')
        return program;  // a program outside the build (mpirun)
    return std::string(TUNER_BIN_DIR) + "/" + program;
}
std::string source_path(const std::string& relative) {
    return std::string(TUNER_SOURCE_DIR) + "/" + relative;
}

std::string temp_dir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "tuner-e2e-XXXXXX").string();
    if (!::mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
    return pattern;
}

std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

void write_file(const std::string& path, const std::string& content) {
    std::ofstream(path, std::ios::binary) << content;
}

bool exists(const std::string& path) { return std::filesystem::exists(path); }

std::size_t count_lines(const std::string& text) {
    std::size_t n = 0;
    for (char c : text) n += c == '\n';
    if (!text.empty() && text.back() != '\n') ++n;
    return n;
}

Run run(const std::string& program, const std::vector<std::string>& args, double timeout_s) {
    const std::string dir = temp_dir();
    const std::string out_path = dir + "/stdout", err_path = dir + "/stderr";
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork failed");
    if (pid == 0) {
        const int in = ::open("/dev/null", O_RDONLY);
        const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ::dup2(in, 0);
        ::dup2(out, 1);
        ::dup2(err, 2);
        std::vector<std::string> argv_s = {bin(program)};
        argv_s.insert(argv_s.end(), args.begin(), args.end());
        std::vector<char*> argv;
        for (auto& a : argv_s) argv.push_back(a.data());
        argv.push_back(nullptr);
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    int status = 0;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(scaled_timeout(timeout_s));
    while (::waitpid(pid, &status, WNOHANG) == 0) {
        if (std::chrono::steady_clock::now() > deadline) {
            ::kill(pid, SIGKILL);
            ::waitpid(pid, &status, 0);
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    Run r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status)
                                    : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    r.out = read_file(out_path);
    r.err = read_file(err_path);
    std::filesystem::remove_all(dir);
    return r;
}

Process start(const std::string& program, const std::vector<std::string>& args) {
    Process p;
    p.dir = temp_dir();
    const std::string out_path = p.dir + "/stdout", err_path = p.dir + "/stderr";
    std::vector<std::string> argv_s = {bin(program)};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork failed");
    if (pid == 0) {
        // The child starts with default signal dispositions and an empty mask, whatever the test
        // runner had, so that what it catches is what it installs itself.
        sigset_t none;
        sigemptyset(&none);
        ::sigprocmask(SIG_SETMASK, &none, nullptr);
        ::signal(SIGINT, SIG_DFL);
        ::signal(SIGTERM, SIG_DFL);
        const int in = ::open("/dev/null", O_RDONLY);
        const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ::dup2(in, 0);
        ::dup2(out, 1);
        ::dup2(err, 2);
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    p.pid = pid;
    return p;
}

namespace {
// The SigCgt mask of /proc/PID/status (hex, bit n-1 for signal n); nullopt once the process is
// gone.
std::optional<unsigned long long> caught_signals(int pid) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("SigCgt:", 0) == 0) return std::stoull(line.substr(7), nullptr, 16);
    return std::nullopt;
}
}  // namespace

bool wait_until_catching(const Process& p, int signal, double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(scaled_timeout(timeout_s));
    while (std::chrono::steady_clock::now() < deadline) {
        // WNOWAIT: leave an exited child for finish() to collect.
        siginfo_t info{};
        if (::waitid(P_PID, static_cast<id_t>(p.pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
            info.si_pid == p.pid)
            return false;
        const auto mask = caught_signals(p.pid);
        if (mask && (*mask >> (signal - 1)) & 1ULL) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
}

void send_signal(const Process& p, int signal) {
    if (p.pid > 0) ::kill(p.pid, signal);
}

Finished finish(Process& p, double timeout_s) {
    Finished r;
    if (p.pid <= 0) return r;
    int status = 0;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(scaled_timeout(timeout_s));
    while (::waitpid(p.pid, &status, WNOHANG) == 0) {
        if (std::chrono::steady_clock::now() > deadline) {
            r.timed_out = true;
            ::kill(p.pid, SIGKILL);
            ::waitpid(p.pid, &status, 0);
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    p.pid = -1;
    r.exited = WIFEXITED(status);
    r.term_signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
    r.exit_code = r.exited ? WEXITSTATUS(status) : 128 + r.term_signal;
    r.out = read_file(p.dir + "/stdout");
    r.err = read_file(p.dir + "/stderr");
    std::error_code ec;
    std::filesystem::remove_all(p.dir, ec);
    return r;
}

std::string csv_without_columns(const std::string& csv, const std::vector<std::string>& names) {
    std::istringstream in(csv);
    std::string line, out;
    std::vector<bool> drop;
    bool header = true;
    while (std::getline(in, line)) {
        std::vector<std::string> cells;
        std::string cell;
        std::istringstream l(line);
        while (std::getline(l, cell, ',')) cells.push_back(cell);
        if (header) {
            for (const auto& c : cells)
                drop.push_back(std::find(names.begin(), names.end(), c) != names.end());
            header = false;
        }
        for (std::size_t i = 0; i < cells.size(); ++i)
            if (i >= drop.size() || !drop[i]) out += cells[i] + ",";
        out += "\n";
    }
    return out;
}

}  // namespace e2e
