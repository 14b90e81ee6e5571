#pragma once
// Strict JSON reading for the project's input files (scenarios, suites): unknown keys, wrong
// types, non-finite numbers and duplicate keys are InputErrors that name the field's path.
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace pendulum {

using Json = nlohmann::ordered_json;  // ordered: some sums follow the file's order

std::string type_name(const Json& j);
std::string join_path(const std::string& parent, const std::string& key);

// Input limits, checked before anything is parsed (the model documentation is silent; the README's
// reliability section documents them): brackets nested deeper than kMaxJsonDepth, and files larger
// than kMaxInputFileBytes, are InputErrors.
inline constexpr std::size_t kMaxJsonDepth = 256;
inline constexpr std::size_t kMaxInputFileBytes = std::size_t{16} << 20;  // 16 MiB

// Parses text; invalid JSON reports "line L, column C", duplicate keys are rejected, and so is
// nesting deeper than max_depth (before the parser runs: nothing recurses over a deep input).
Json parse_strict_json(const std::string& text, const std::string& source,
                       std::size_t max_depth = kMaxJsonDepth);
// Reads a whole file (InputError if missing, unreadable, a folder, or larger than max_bytes;
// a device such as /dev/zero is read up to the limit and then refused).
std::string read_text_file(const std::string& path, const std::string& what,
                           std::size_t max_bytes = kMaxInputFileBytes);
// Text of user input for an error message: at most `max` characters, then "... (N characters)".
std::string capped(const std::string& text, std::size_t max = 40);

// Reads one JSON object, field by field, with the path of each field for messages.
class ObjectReader {
  public:
    ObjectReader(const Json& j, std::string path, const std::string& source);

    [[noreturn]] void fail(const std::string& field, const std::string& problem) const;
    std::string field(const std::string& key) const { return join_path(path_, key); }
    void allow_only(std::initializer_list<std::string_view> keys) const {
        allow_only(std::span<const std::string_view>(keys.begin(), keys.size()));
    }
    void allow_only(std::span<const std::string_view> keys) const;
    bool has(const std::string& key) const { return j_.contains(key); }
    const Json& at(const std::string& key) const { return j_.at(key); }

    std::optional<double> number(const std::string& key) const;
    double required_number(const std::string& key) const;
    std::optional<std::string> string(const std::string& key) const;
    std::string required_string(const std::string& key) const;

  private:
    const Json& j_;
    std::string path_;
    const std::string& source_;
};

void require_positive(const ObjectReader& r, const std::string& key, double x);
void require_non_negative(const ObjectReader& r, const std::string& key, double x);

}  // namespace pendulum
