#include "apps/service/serve_cli.hpp"

#include <fmt/format.h>
#include <httplib.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "apps/common/app_common.hpp"
#include "apps/common/job_fields.hpp"
#include "core/atomic_file.hpp"
#include "core/errors.hpp"
#include "core/json_reader.hpp"

namespace pendulum::serve {

namespace {

using ojson = nlohmann::ordered_json;

// Talks to a `tuner serve`; every failure becomes a UsageError (the server refused: exit 2) or a
// runtime_error (unreachable, bad answer: exit 1).
class ServiceClient {
  public:
    ServiceClient(const std::string& url, const std::string& token_file) : url_(url) {
        if (url.rfind("http://", 0) != 0)
            throw app::UsageError("--server", fmt::format("'{}' is not an http:// URL", url));
        std::string rest = url.substr(7);
        while (!rest.empty() && rest.back() == '/') rest.pop_back();
        if (rest.empty() || rest.find('/') != std::string::npos)
            throw app::UsageError("--server", fmt::format("'{}' must be http://HOST[:PORT]", url));
        client_ = std::make_unique<httplib::Client>("http://" + rest);
        client_->set_connection_timeout(5);
        client_->set_tcp_nodelay(true);
        client_->set_read_timeout(60);
        if (!token_file.empty())
            headers_.emplace("Authorization",
                             "Bearer " + app::read_token_file("--token-file", token_file));
    }

    // The answer's body; throws unless the status is 2xx.
    std::string get(const std::string& path, const std::string& accept = "application/json") {
        auto h = headers_;
        h.emplace("Accept", accept);
        return check(client_->Get(path, h), path);
    }
    std::string post(const std::string& path, const std::string& body) {
        return check(client_->Post(path, headers_, body, "application/json"), path);
    }
    ojson get_json(const std::string& path) { return parse(get(path), path); }
    ojson post_json(const std::string& path, const std::string& body) {
        return parse(post(path, body), path);
    }

  private:
    static ojson parse(const std::string& body, const std::string& path) {
        try {
            return ojson::parse(body);
        } catch (const std::exception&) {
            throw std::runtime_error(fmt::format("{}: the server's answer is not JSON", path));
        }
    }
    std::string check(const httplib::Result& r, const std::string& path) {
        if (!r)
            throw std::runtime_error(
                fmt::format("cannot reach {}{}: {}", url_, path, httplib::to_string(r.error())));
        if (r->status >= 200 && r->status < 300) return r->body;
        std::string message = fmt::format("HTTP {}", r->status), field;
        try {
            const auto j = nlohmann::json::parse(r->body);
            if (j.contains("error") && j["error"].is_string())
                message = j["error"].get<std::string>();
            if (j.contains("field") && j["field"].is_string())
                field = j["field"].get<std::string>();
        } catch (const std::exception&) {
        }
        if (r->status >= 500) throw std::runtime_error(fmt::format("server: {}", message));
        // The service names the job field at fault ("max_evals", "bounds.c"); the user typed its
        // flag: "--max-evals: must be at least 1", as tuner says it (apps/common/job_fields.hpp).
        const app::JobField* job_field = app::job_field(field.substr(0, field.find_first_of(".[")));
        if (job_field && message.rfind(field + ": ", 0) == 0)
            throw app::UsageError(std::string(job_field->flag), message.substr(field.size() + 2));
        throw app::UsageError("--server", fmt::format("HTTP {}: {}", r->status, message));
    }

    std::string url_;
    std::unique_ptr<httplib::Client> client_;
    httplib::Headers headers_;
};

ojson job_body(const ClientJobFlags& f) {
    ojson body;
    if (!f.controller.empty()) body["controller"] = f.controller;
    if (!f.scenario.empty()) {
        std::error_code ec;
        if (std::filesystem::is_regular_file(f.scenario, ec)) {
            // A local file goes inline: the server never reads a path a request names. It is
            // read as the tuner reads a scenario (size and nesting capped, duplicate keys
            // refused, the keys' order kept), so that nothing recurses over a deep file.
            try {
                body["scenario"] =
                    parse_strict_json(read_text_file(f.scenario, "scenario file"), f.scenario);
            } catch (const InputError& e) {
                throw app::UsageError("--scenario", e.what());
            }
        } else {
            std::string name = std::filesystem::path(f.scenario).filename().string();
            if (name.size() > 5 && name.ends_with(".json")) name.resize(name.size() - 5);
            if (f.scenario.find('/') != std::string::npos || f.scenario.ends_with(".json"))
                throw app::UsageError(
                    "--scenario",
                    fmt::format("{}: no such file (give a file or a shipped scenario's name)",
                                f.scenario));
            body["scenario"] = name;
        }
    }
    if (!f.algo.empty()) body["algo"] = f.algo;
    if (f.seed) body["seed"] = *f.seed;
    if (f.max_evals) body["max_evals"] = *f.max_evals;
    if (f.time_limit) body["time_limit"] = *f.time_limit;
    if (f.target) body["target"] = *f.target;
    if (f.swarm) body["swarm"] = *f.swarm;
    if (f.iterations) body["iterations"] = *f.iterations;
    // The command line's text form, sent as the JSON form the service takes.
    if (!f.bounds.empty()) body["bounds"] = app::bounds_text_to_json("--bounds", f.bounds);
    return body;
}

std::string job_path(const std::string& id) {
    if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
        throw app::UsageError("ID", fmt::format("'{}' is not a job id", id));
    return "/v1/jobs/" + id;
}

int print_result(const ojson& job) {
    const std::string status = job.value("status", "");
    if (job.contains("result") && !job["result"].is_null())
        std::puts(job["result"].dump(2).c_str());
    app::flush_stdout();
    if (status == "done") return app::kExitOk;
    std::fprintf(stderr, "tuner: failure: job %lld is %s%s%s\n",
                 static_cast<long long>(job.value("id", 0LL)), status.c_str(),
                 job.contains("error") && job["error"].is_string() ? ": " : "",
                 job.contains("error") && job["error"].is_string()
                     ? job["error"].get<std::string>().c_str()
                     : "");
    return app::kExitFailure;
}

}  // namespace

std::optional<int> run_service_command(ServiceCommands& c) {
    if (c.serve->parsed()) {
        app::set_log_level(c.serve_log_level);
        return run_serve(c.serve_options);
    }
    auto wait_for_end = [&](ServiceClient& client, const std::string& path) {
        for (;;) {
            ojson job = client.get_json(path);
            const std::string s = job.value("status", "");
            if (s != "queued" && s != "running") return job;
            std::this_thread::sleep_for(std::chrono::duration<double>(c.poll_s));
        }
    };
    if (c.submit->parsed()) {
        ServiceClient client(c.server, c.token_file);
        const ojson created = client.post_json("/v1/jobs", job_body(c.job).dump());
        if (!c.wait) {
            std::puts(created.dump().c_str());
            return app::kExitOk;
        }
        return print_result(
            wait_for_end(client, "/v1/jobs/" + std::to_string(created.value("id", 0LL))));
    }
    if (c.status->parsed()) {
        ServiceClient client(c.server, c.token_file);
        if (!c.job_id.empty()) {
            std::puts(client.get_json(job_path(c.job_id)).dump(2).c_str());
            return app::kExitOk;
        }
        std::string query;
        if (!c.status_filter.empty()) query += "status=" + c.status_filter;
        if (c.limit > 0) query += (query.empty() ? "" : "&") + fmt::format("limit={}", c.limit);
        std::puts(client.get_json("/v1/jobs" + (query.empty() ? "" : "?" + query)).dump(2).c_str());
        return app::kExitOk;
    }
    if (c.fetch->parsed()) {
        ServiceClient client(c.server, c.token_file);
        const std::string path = job_path(c.job_id);
        if (!c.history_path.empty()) app::check_output_flag("--history", c.history_path);
        ojson job = c.wait ? wait_for_end(client, path) : client.get_json(path);
        std::optional<std::string> history;
        if (!c.history_path.empty()) {
            const bool json = c.history_path.ends_with(".json");
            history = client.get(path + "/history", json ? "application/json" : "text/csv");
            if (job.contains("result") && job["result"].is_object())
                job["result"]["history"] = c.history_path;
        }
        // As `tuner` does: the result first, then the file, so that a late write failure (a full
        // disk) names the flag and the file and exits 1 without losing the printed result.
        if (job["result"].is_null()) {
            if (history) app::write_output_flag("--history", c.history_path, *history);
            std::fprintf(stderr, "tuner: failure: job %s is %s; it has no result\n",
                         c.job_id.c_str(), job.value("status", "").c_str());
            return app::kExitFailure;
        }
        const int rc = print_result(job);
        if (history) app::write_output_flag("--history", c.history_path, *history);
        return rc;
    }
    return std::nullopt;
}

}  // namespace pendulum::serve
