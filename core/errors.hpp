#pragma once
// Typed errors raised by the library. Only apps/ prints them and chooses exit codes.
#include <stdexcept>
#include <string>

namespace pendulum {

// Bad input from a user: a scenario file, a gain vector, a controller name.
// what() reads "SOURCE: FIELD: PROBLEM", e.g. "paper.json: disturbance[1].frequency: must be > 0",
// so that one line on stderr names the file and the field.
class InputError : public std::runtime_error {
  public:
    InputError(std::string source, std::string field, std::string problem)
        : std::runtime_error(compose(source, field, problem)),
          source_(std::move(source)),
          field_(std::move(field)),
          problem_(std::move(problem)) {}

    const std::string& source() const noexcept { return source_; }
    const std::string& field() const noexcept { return field_; }
    const std::string& problem() const noexcept { return problem_; }

  private:
    static std::string compose(const std::string& source, const std::string& field,
                               const std::string& problem) {
        std::string out;
        if (!source.empty()) out += source + ": ";
        if (!field.empty()) out += field + ": ";
        return out + problem;
    }
    std::string source_, field_, problem_;
};

}  // namespace pendulum
