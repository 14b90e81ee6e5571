#pragma once
// The fields of a tuning job, one table for every door. JSON (a service request's body, a
// suite's problems and budget) names a field by `name`; the command line (`tuner`, `tuner
// submit`) by `flag`. The tuning library validates fields and throws FieldError naming the
// field; only the edges translate: run_guarded says the flag, the service says the field, and
// the client turns the service's field back into the flag the user typed.
#include <stdexcept>
#include <string>
#include <string_view>

namespace pendulum::app {

struct JobField {
    std::string_view name;  // the JSON key
    std::string_view flag;  // the command line's flag
    bool service;           // a key of a service request (POST /v1/jobs, tuner submit)
    bool suite_problem;     // a key of a suite's problem
};

// In the order the tuner validates them. Each door words its own help (its defaults differ).
inline constexpr JobField kJobFields[] = {
    {"controller", "--controller", true, true},
    {"scenario", "--scenario", true, true},
    {"algo", "--algo", true, false},
    {"seed", "--seed", true, false},
    {"threads", "--threads", false, false},  // the server has its own (--workers)
    {"max_evals", "--max-evals", true, false},
    {"time_limit", "--time-limit", true, false},
    {"target", "--target", true, false},
    {"swarm", "--swarm", true, false},
    {"iterations", "--iterations", true, false},
    {"bounds", "--bounds", true, true},  // JSON {"c": [1, 10]}; the command line c=1:10
};

// The entry of a JSON key or of a flag; nullptr when it is none.
const JobField* job_field(std::string_view name);
const JobField* job_field_of_flag(std::string_view flag);
// The entry of `name`, which must be in the table (a programming error otherwise).
const JobField& job_field_entry(std::string_view name);
// The flag of a job field, as a std::string for CLI11's add_option.
std::string job_flag(std::string_view name);

// A job field with a bad value. what() reads "FIELD: PROBLEM" ("max_evals: must be at least 1,
// got 0"); run_guarded prints "--max-evals: must be at least 1, got 0".
class FieldError : public std::runtime_error {
  public:
    FieldError(std::string field, std::string problem)
        : std::runtime_error(field + ": " + problem),
          field_(std::move(field)),
          problem_(std::move(problem)) {}
    const std::string& field() const noexcept { return field_; }
    const std::string& problem() const noexcept { return problem_; }
    // The message in the command line's words: "--max-evals: PROBLEM".
    std::string flag_message() const;

  private:
    std::string field_, problem_;
};

}  // namespace pendulum::app
