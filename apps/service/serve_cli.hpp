#pragma once
// The service's subcommands of `tuner`: `serve` (the server) and the clients `submit`, `status`
// and `fetch`. tuner.cpp adds them and calls run_service_command first.
#include <CLI/CLI.hpp>
#include <memory>
#include <optional>
#include <string>

#include "apps/service/serve.hpp"

namespace pendulum::serve {

struct ClientJobFlags {
    std::string controller, algo, scenario, bounds;
    std::optional<std::int64_t> seed, max_evals, swarm, iterations;
    std::optional<double> time_limit, target;
};

struct ServiceCommands {
    CLI::App* serve = nullptr;
    CLI::App* submit = nullptr;
    CLI::App* status = nullptr;
    CLI::App* fetch = nullptr;
    ServeOptions serve_options;
    std::string serve_log_level = "info";
    std::string server = "http://127.0.0.1:8080";
    std::string token_file;
    ClientJobFlags job;
    bool wait = false;
    double poll_s = 0.2;
    std::string job_id;
    std::string status_filter;
    int limit = 0;
    std::string history_path;
};

std::unique_ptr<ServiceCommands> add_service_commands(CLI::App& app);

// The exit code when one of the service's subcommands was given, else std::nullopt.
std::optional<int> run_service_command(ServiceCommands& commands);

}  // namespace pendulum::serve
