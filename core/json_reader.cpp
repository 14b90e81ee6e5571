#include "core/json_reader.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "core/errors.hpp"

namespace pendulum {

std::string join_path(const std::string& parent, const std::string& key) {
    return parent.empty() ? key : parent + "." + key;
}

std::string type_name(const Json& j) {
    if (j.is_null()) return "null";
    if (j.is_boolean()) return "a boolean";
    if (j.is_number()) return "a number";
    if (j.is_string()) return "a string";
    if (j.is_array()) return "an array";
    return "an object";
}

ObjectReader::ObjectReader(const Json& j, std::string path, const std::string& source)
    : j_(j), path_(std::move(path)), source_(source) {
    if (!j_.is_object()) fail(path_, "must be an object, got " + type_name(j_));
}

void ObjectReader::fail(const std::string& field, const std::string& problem) const {
    throw InputError(source_, field.empty() ? "(top level)" : field, problem);
}

void ObjectReader::allow_only(std::span<const std::string_view> keys) const {
    for (auto it = j_.begin(); it != j_.end(); ++it) {
        bool known = false;
        for (auto k : keys) known = known || (k == it.key());
        if (!known)
            fail(field(it.key()),
                 fmt::format("unknown key (expected one of: {})", fmt::join(keys, ", ")));
    }
}

std::optional<double> ObjectReader::number(const std::string& key) const {
    if (!j_.contains(key)) return std::nullopt;
    const Json& v = j_.at(key);
    if (!v.is_number()) fail(field(key), "must be a number, got " + type_name(v));
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(field(key), "must be finite");
    return x;
}

double ObjectReader::required_number(const std::string& key) const {
    if (!j_.contains(key)) fail(field(key), "is required");
    return *number(key);
}

std::optional<std::string> ObjectReader::string(const std::string& key) const {
    if (!j_.contains(key)) return std::nullopt;
    const Json& v = j_.at(key);
    if (!v.is_string()) fail(field(key), "must be a string, got " + type_name(v));
    return v.get<std::string>();
}

std::string ObjectReader::required_string(const std::string& key) const {
    if (!j_.contains(key)) fail(field(key), "is required");
    return *string(key);
}

void require_positive(const ObjectReader& r, const std::string& key, double x) {
    if (!(x > 0)) r.fail(r.field(key), fmt::format("must be > 0, got {}", x));
}

void require_non_negative(const ObjectReader& r, const std::string& key, double x) {
    if (!(x >= 0)) r.fail(r.field(key), fmt::format("must be >= 0, got {}", x));
}

std::string capped(const std::string& text, std::size_t max) {
    if (text.size() <= max) return text;
    return text.substr(0, max) + fmt::format("... ({} characters)", text.size());
}

std::string read_text_file(const std::string& path, const std::string& what,
                           std::size_t max_bytes) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
        throw InputError(path, "", "is a directory, not a " + what);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "", "cannot open " + what + " (missing or unreadable)");
    std::string text;
    char chunk[65536];
    while (in) {
        in.read(chunk, sizeof chunk);
        text.append(chunk, static_cast<std::size_t>(in.gcount()));
        if (text.size() > max_bytes)
            throw InputError(path, "",
                             fmt::format("{} is larger than {} MiB", what, max_bytes >> 20));
    }
    if (in.bad()) throw InputError(path, "", "cannot read " + what);
    return text;
}

namespace {

// Where the parser is, for naming a duplicate key by its full path ("plant_variants[1].J").
struct Frame {
    bool object = true;
    std::set<std::string> keys;
    std::string key;        // object: the key being read
    std::size_t count = 0;  // array: elements completed
};

std::string frame_path(const std::vector<Frame>& frames) {
    std::string path;
    for (std::size_t i = 0; i + 1 < frames.size(); ++i) {
        const Frame& f = frames[i];
        path += f.object ? (path.empty() ? "" : ".") + f.key : fmt::format("[{}]", f.count);
    }
    return path;
}

// Caps every quoted token ('...') of a parser message: nlohmann echoes the offending text, which
// may be a 10^6-digit number.
std::string cap_quoted(const std::string& message) {
    std::string out;
    std::size_t pos = 0;
    while (pos < message.size()) {
        const auto open = message.find('\'', pos);
        const auto close = open == std::string::npos ? open : message.find('\'', open + 1);
        if (close == std::string::npos) {
            out += message.substr(pos);
            break;
        }
        out += message.substr(pos, open + 1 - pos) +
               capped(message.substr(open + 1, close - open - 1)) + "'";
        pos = close + 1;
    }
    return capped(out, 300);
}

// "[json.exception.parse_error.101] parse error at line 3, column 12: syntax error ..." → the
// part after the position; other nlohmann messages lose only their "[json.exception.*] " tag.
std::string parse_error_reason(const std::string& what) {
    if (const auto column = what.find("column "); column != std::string::npos)
        if (const auto colon = what.find(": ", column); colon != std::string::npos)
            return cap_quoted(what.substr(colon + 2));
    if (const auto tag = what.find("] "); tag != std::string::npos)
        return cap_quoted(what.substr(tag + 2));
    return cap_quoted(what);
}

// Where brackets (outside strings) first nest deeper than max_depth: the byte offset, or npos.
std::size_t too_deep_at(const std::string& text, std::size_t max_depth) {
    std::size_t depth = 0;
    bool in_string = false, escaped = false;
    for (std::size_t i = 0; i < text.size(); ++i) {
        const char ch = text[i];
        if (in_string) {
            if (escaped)
                escaped = false;
            else if (ch == '\\')
                escaped = true;
            else if (ch == '"')
                in_string = false;
        } else if (ch == '"') {
            in_string = true;
        } else if (ch == '[' || ch == '{') {
            if (++depth > max_depth) return i;
        } else if ((ch == ']' || ch == '}') && depth > 0) {
            --depth;
        }
    }
    return std::string::npos;
}

std::pair<std::size_t, std::size_t> line_and_column(const std::string& text, std::size_t byte) {
    std::size_t line = 1, col = 1;
    const std::size_t stop = std::min<std::size_t>(byte > 0 ? byte - 1 : 0, text.size());
    for (std::size_t i = 0; i < stop; ++i) {
        if (text[i] == '\n') {
            ++line;
            col = 1;
        } else {
            ++col;
        }
    }
    return {line, col};
}

}  // namespace

// Parses with a callback that rejects duplicate keys (nlohmann would keep one silently).
Json parse_strict_json(const std::string& text, const std::string& source, std::size_t max_depth) {
    if (const auto at = too_deep_at(text, max_depth); at != std::string::npos) {
        const auto [line, col] = line_and_column(text, at + 1);
        throw InputError(source, fmt::format("line {}, column {}", line, col),
                         fmt::format("nested deeper than {} levels", max_depth));
    }
    std::vector<Frame> frames;
    std::optional<std::string> duplicate;
    auto element_done = [&] {
        if (!frames.empty() && !frames.back().object) ++frames.back().count;
    };
    auto cb = [&](int, Json::parse_event_t event, Json& parsed) {
        switch (event) {
            case Json::parse_event_t::object_start:
                frames.push_back({true, {}, {}, 0});
                break;
            case Json::parse_event_t::array_start:
                frames.push_back({false, {}, {}, 0});
                break;
            case Json::parse_event_t::object_end:
            case Json::parse_event_t::array_end:
                if (!frames.empty()) frames.pop_back();
                element_done();
                break;
            case Json::parse_event_t::key: {
                Frame& f = frames.back();
                f.key = parsed.get<std::string>();
                if (!f.keys.insert(f.key).second && !duplicate) {
                    const std::string parent = frame_path(frames);
                    duplicate = parent.empty() ? f.key : parent + "." + f.key;
                }
                break;
            }
            case Json::parse_event_t::value:
                element_done();
                break;
        }
        return true;
    };
    try {
        Json j = Json::parse(text, cb, /*allow_exceptions=*/true, /*ignore_comments=*/false);
        if (duplicate) throw InputError(source, *duplicate, "duplicate key");
        return j;
    } catch (const Json::parse_error& e) {
        const auto [line, col] = line_and_column(text, e.byte);
        throw InputError(source, fmt::format("line {}, column {}", line, col),
                         "invalid JSON: " + parse_error_reason(e.what()));
    } catch (const Json::exception& e) {
        // e.g. out_of_range.406, "number overflow parsing '1e400'": no position comes with it,
        // so find the quoted token in the text.
        const std::string what = e.what();
        std::string field;
        // (the token search below is bounded by the text's size; the message itself is capped)
        if (const auto open = what.rfind(" '"), close = what.rfind('\'');
            open != std::string::npos && close > open + 2) {
            const std::string token = what.substr(open + 2, close - open - 2);
            if (const auto at = text.find(token); at != std::string::npos) {
                const auto [line, col] = line_and_column(text, at + 1);
                field = fmt::format("line {}, column {}", line, col);
            }
        }
        throw InputError(source, field, "invalid JSON: " + parse_error_reason(what));
    }
}

}  // namespace pendulum
