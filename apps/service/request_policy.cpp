#include "apps/service/request_policy.hpp"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <netinet/in.h>

#include <algorithm>
#include <cctype>
#include <limits>

#include "apps/common/app_common.hpp"
#include "core/json_reader.hpp"

namespace pendulum::serve {

namespace {

std::string lower(std::string t) {
    for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return t;
}

std::string without_trailing_slashes(std::string o) {
    while (!o.empty() && o.back() == '/') o.pop_back();
    return o;
}

}  // namespace

OriginPolicy::OriginPolicy(const std::string& bind, const std::vector<std::string>& allow_origins)
    : bind_(bind),
      loopback_(bind == "127.0.0.1" || bind == "localhost" || bind == "::1"),
      any_address_(bind == "0.0.0.0" || bind == "::") {
    for (const auto& o : allow_origins)
        allowed_origins_.push_back(without_trailing_slashes(lower(o)));
}

bool OriginPolicy::host_allowed(const std::string& host_header) const {
    const std::string h = lower(host_header);
    const std::string port = ":" + std::to_string(port_);
    std::vector<std::string> own;
    if (loopback_)
        own = {"127.0.0.1", "localhost", "[::1]"};
    else if (bind_.find(':') != std::string::npos)
        own = {"[" + lower(bind_) + "]"};
    else
        own = {lower(bind_)};
    for (const auto& o : own)
        if (h == o + port || (port_ == 80 && h == o)) return true;
    for (const auto& o : allowed_origins_)
        if (h == o.substr(o.find("://") + 3)) return true;
    if (any_address_) {  // an IP literal with this port: no DNS name to rebind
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
}

bool OriginPolicy::origin_allowed(const std::string& origin, const std::string& host) const {
    const std::string o = without_trailing_slashes(lower(origin));
    const bool same_origin = !host.empty() && o == "http://" + lower(host);
    return same_origin ||
           std::find(allowed_origins_.begin(), allowed_origins_.end(), o) != allowed_origins_.end();
}

std::vector<std::string> header_values(const httplib::Request& req, const char* name) {
    std::vector<std::string> out;
    const auto range = req.headers.equal_range(name);
    for (auto it = range.first; it != range.second; ++it) out.push_back(it->second);
    return out;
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

namespace {

std::optional<Refusal> screen_addresses(const httplib::Request& req, const OriginPolicy& policy) {
    const auto hosts = header_values(req, "Host");
    if (hosts.size() > 1) return Refusal{400, "Host", "Host: given more than once"};
    if (!hosts.empty() && !policy.host_allowed(hosts[0]))
        return Refusal{403, "Host",
                       fmt::format("Host: '{}' is not this server's address (a name the server "
                                   "should answer to goes in --allow-origin)",
                                   capped(hosts[0], 100))};
    const auto origins = header_values(req, "Origin");
    if (!origins.empty() && !(origins.size() == 1 &&
                              policy.origin_allowed(origins[0], hosts.size() == 1 ? hosts[0] : "")))
        return Refusal{403, "Origin",
                       fmt::format("Origin: '{}' may not use this server (see --allow-origin)",
                                   capped(origins[0], 100))};
    return std::nullopt;
}

std::optional<Refusal> screen_body(const httplib::Request& req) {
    for (const auto& e : header_values(req, "Content-Encoding"))
        if (lower(e) != "identity")
            return Refusal{415, "Content-Encoding",
                           fmt::format("Content-Encoding: '{}' is not accepted; send the body as "
                                       "it is",
                                       capped(e, 40))};
    bool chunked = false;
    for (const auto& t : header_values(req, "Transfer-Encoding")) {
        if (lower(t) != "chunked")
            return Refusal{
                501, "Transfer-Encoding",
                fmt::format("Transfer-Encoding: '{}' is not accepted (chunked is)", capped(t, 40))};
        chunked = true;
    }
    std::uint64_t length = 0;
    const auto lengths = header_values(req, "Content-Length");
    if (lengths.size() > 1 || (chunked && !lengths.empty()))
        return Refusal{400, "Content-Length", "Content-Length: ambiguous framing"};
    if (!lengths.empty()) {
        const auto v = parse_id(lengths[0]);
        if (!v || lengths[0].empty())
            return Refusal{400, "Content-Length", "Content-Length: not a number"};
        length = static_cast<std::uint64_t>(*v);
        if (length > kMaxBodyBytes) return Refusal{413, "body", "body: larger than 1 MiB"};
    }
    if (req.method == "POST") {
        const auto types = header_values(req, "Content-Type");
        const std::string type = types.size() == 1 ? lower(types[0]) : std::string();
        const bool json = type.rfind("application/json", 0) == 0 &&
                          (type.size() == 16 || type[16] == ';' || type[16] == ' ');
        if (!json)
            return Refusal{415, "Content-Type", "Content-Type: a POST must be application/json"};
    } else if (chunked || length > 0) {
        return Refusal{400, "body", fmt::format("body: a {} request has none", req.method)};
    }
    return std::nullopt;
}

}  // namespace

std::optional<Refusal> screen_request(const httplib::Request& req, const OriginPolicy& policy) {
    if (auto r = screen_addresses(req, policy)) return r;
    return screen_body(req);
}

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

std::optional<Refusal> check_bearer(const httplib::Request& req, const std::string& token) {
    if (token.empty()) return std::nullopt;
    const auto auth = header_values(req, "Authorization");
    if (auth.size() == 1 && same_secret(auth[0], "Bearer " + token)) return std::nullopt;
    return Refusal{401, "Authorization",
                   auth.empty() ? "Authorization: a Bearer token is required"
                                : "Authorization: the token is not valid"};
}

void validate_serve_options(const ServeOptions& options) {
    using app::UsageError;
    if (options.workers < 1 || options.workers > kMaxWorkers)
        throw UsageError("--workers",
                         fmt::format("must be 1 to {}, got {}", kMaxWorkers, options.workers));
    if (!(options.max_job_work > 0)) throw UsageError("--max-job-work", "must be > 0");
    for (const auto& o : options.allow_origins)
        if (o.rfind("http://", 0) != 0 && o.rfind("https://", 0) != 0)
            throw UsageError("--allow-origin",
                             fmt::format("'{}' is not an origin (http://HOST[:PORT])", o));
    if (!(options.header_timeout_s > 0 && options.header_timeout_s <= 3600))
        throw UsageError("--header-timeout", "must be > 0 and at most 3600 seconds");
    if (options.max_client_connections < 1)
        throw UsageError("--max-client-connections", "must be at least 1");
    if (options.queue_limit < 1)
        throw UsageError("--queue-limit",
                         fmt::format("must be at least 1, got {}", options.queue_limit));
    if (options.port < 0 || options.port > 65535)
        throw UsageError("--port", fmt::format("must be 0..65535, got {}", options.port));
    if (options.db.empty()) throw UsageError("--db", "empty path");
}

}  // namespace pendulum::serve
