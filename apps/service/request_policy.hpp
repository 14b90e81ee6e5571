#pragma once
// What `tuner serve` checks of a request before any handler runs, as functions of the request
// alone (tested on their own in tests/test_serve_policy.cpp): whose addresses and origins the
// server answers (DNS rebinding, cross-site requests), what a request's head may be (framing,
// encodings, sizes, the JSON content type of a POST), and the bearer token.
#include <httplib.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "apps/service/serve.hpp"

namespace pendulum::serve {

// A request refused before its handler: the HTTP status, the field (header) at fault, the message.
struct Refusal {
    int status = 400;
    std::string field, message;
};

// The largest body a request may have (a job's body with its inline scenario).
inline constexpr std::uint64_t kMaxBodyBytes = 1 << 20;

// Which Host and Origin values are this server's own: the address it listens on (for loopback:
// 127.0.0.1, localhost and [::1]) with its port, any IP literal when it listens on every address,
// and what --allow-origin names.
class OriginPolicy {
  public:
    OriginPolicy(const std::string& bind, const std::vector<std::string>& allow_origins);
    void set_port(int port) { port_ = port; }  // once bound
    bool loopback() const { return loopback_; }
    bool host_allowed(const std::string& host_header) const;
    // `origin` from the Origin header; `host` the request's one Host header (or empty).
    bool origin_allowed(const std::string& origin, const std::string& host) const;

  private:
    std::string bind_;
    std::vector<std::string> allowed_origins_;  // lower case, no trailing '/'
    bool loopback_ = false, any_address_ = false;
    int port_ = 0;
};

// Every value of a header, whole (cpp-httplib's get_header_value stops at a NUL).
std::vector<std::string> header_values(const httplib::Request& req, const char* name);

// A non-negative decimal integer (a job id, a Content-Length, a query's limit); nullopt for
// anything else or a value above 2^63 - 1. The empty text reads as 0.
std::optional<std::int64_t> parse_id(const std::string& text);

// The head's checks, in order: Host, Origin, Content-Encoding, Transfer-Encoding,
// Content-Length, and the Content-Type of a POST (a cross-site form or a no-preflight fetch
// cannot send application/json); a GET or DELETE has no body.
std::optional<Refusal> screen_request(const httplib::Request& req, const OriginPolicy& policy);

// The whole header value against "Bearer TOKEN", in time that depends on the lengths only.
bool same_secret(const std::string& given, const std::string& expected);

// 401 unless the request carries exactly one Authorization: Bearer TOKEN (no token: all pass).
std::optional<Refusal> check_bearer(const httplib::Request& req, const std::string& token);

// The options' checks, before anything is opened: UsageError naming the flag.
void validate_serve_options(const ServeOptions& options);

}  // namespace pendulum::serve
