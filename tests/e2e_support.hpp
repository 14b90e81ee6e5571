#pragma once
// Runs the project's binaries as a user would and captures what they print.
#include <string>
#include <vector>

namespace e2e {

struct Run {
    int exit_code = -1;
    std::string out, err;
};

// Every wait bound of the harness (run, wait_until_catching, finish, and the serve harness's) is
// multiplied by TUNER_TEST_TIMEOUT_SCALE when it is set (a number >= 1; anything else is an error
// that fails the first test using it). scripts/sanitize.sh sets it: the same test under ASan or
// TSan is several times slower, and more so on a loaded machine, and a bound that expires there
// kills a program that was only slow (exit 137). Unset (the normal build), the bounds are as
// written.
double timeout_scale();
// `seconds` times timeout_scale().
double scaled_timeout(double seconds);

// Runs build/bin/PROGRAM (or PROGRAM itself when it is an absolute path) with args (no shell),
// optional stdin text; times out after scaled_timeout(timeout_s).
Run run(const std::string& program, const std::vector<std::string>& args, double timeout_s = 120);

// What a failed expectation prints about a run: its exit code, stdout and stderr.
std::string describe(const Run& r);

// Sets an environment variable for the object's lifetime (programs started meanwhile inherit
// it), then removes it.
class ScopedEnv {
  public:
    ScopedEnv(std::string name, const std::string& value);
    ~ScopedEnv();
    ScopedEnv(const ScopedEnv&) = delete;
    ScopedEnv& operator=(const ScopedEnv&) = delete;

  private:
    std::string name_;
};

std::string bin(const std::string& program);
std::string source_path(const std::string& relative);
// A fresh empty folder under the system temp folder.
std::string temp_dir();
std::string read_file(const std::string& path);
void write_file(const std::string& path, const std::string& content);
bool exists(const std::string& path);
std::size_t count_lines(const std::string& text);
// A CSV text without the columns whose header cell is one of `names` (the columns that measure
// time, which are the only ones allowed to differ between two runs of the same work).
std::string csv_without_columns(const std::string& csv, const std::vector<std::string>& names);

// A program started in the background (for sending it a signal while it runs).
struct Process {
    int pid = -1;
    std::string dir;  // holds its stdout and stderr until finish()
};
// Like run(), but returns at once; stdin is /dev/null, stdout and stderr go to files.
Process start(const std::string& program, const std::vector<std::string>& args);
// True once the process catches `signal` (Linux: SigCgt in /proc/PID/status), i.e. its handler is
// installed; false if it exited or scaled_timeout(timeout_s) passed first.
bool wait_until_catching(const Process& p, int signal, double timeout_s);
// Sends `signal` to the process.
void send_signal(const Process& p, int signal);

struct Finished : Run {
    bool exited = false;     // exited normally (exit_code is its status)
    int term_signal = 0;     // killed by this signal (exit_code is then 128 + it)
    bool timed_out = false;  // still running after the timeout: killed with SIGKILL
};
// Waits at most scaled_timeout(timeout_s) for the process (then SIGKILL), collects its output,
// removes `dir`.
Finished finish(Process& p, double timeout_s);

}  // namespace e2e
