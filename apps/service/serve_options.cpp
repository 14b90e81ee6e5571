// The option declarations of `tuner serve`, `submit`, `status` and `fetch` (serve_cli.hpp), apart
// from the code that runs them (serve_cli.cpp), so that the `tuner` program can offer and parse
// the service's subcommands without linking the service's libraries (cpp-httplib with OpenSSL,
// SQLite): it hands a parsed service command over to `tuner-service` (apps/tuner.cpp).
#include "apps/common/app_common.hpp"
#include "apps/common/job_fields.hpp"
#include "apps/service/serve_cli.hpp"
#include "core/controller.hpp"

namespace pendulum::serve {

std::unique_ptr<ServiceCommands> add_service_commands(CLI::App& app) {
    auto c = std::make_unique<ServiceCommands>();
    auto& o = c->serve_options;
    c->serve = app.add_subcommand(
        "serve", "run the tuning service (HTTP jobs, SQLite job store, dashboard)");
    c->serve->add_option("--bind", o.bind, "address to listen on (loopback by default)")
        ->capture_default_str();
    c->serve->add_option("--port", o.port, "TCP port (0: any free port, printed on stdout)")
        ->capture_default_str();
    c->serve->add_option("--db", o.db, "SQLite job store")->capture_default_str();
    c->serve->add_option("--workers", o.workers, "jobs run at once")->capture_default_str();
    c->serve->add_option("--queue-limit", o.queue_limit, "jobs waiting at most (more: 429)")
        ->capture_default_str();
    c->serve->add_option("--token-file", o.token_file,
                         "require Authorization: Bearer <first line of this file>");
    c->serve->add_flag("--resume", o.resume,
                       "run the jobs a crash or stop interrupted again (same seed, same result)");
    c->serve->add_option("--log-level", c->serve_log_level, "trace, debug, info, warn, error, off")
        ->capture_default_str();
    c->serve
        ->add_option("--max-job-work", o.max_job_work,
                     "plant steps a job may take (variants x samples x evaluations); more: 400")
        ->capture_default_str();
    c->serve->add_option("--allow-origin", o.allow_origins,
                         "also accept requests from this origin (http://HOST:PORT; repeatable)");
    c->serve
        ->add_option("--header-timeout", o.header_timeout_s,
                     "seconds a request's head may take to arrive (then the connection is closed)")
        ->capture_default_str();
    c->serve
        ->add_option("--max-client-connections", o.max_client_connections,
                     "connections one client address may hold at once (more are refused)")
        ->capture_default_str()
        ->check(app::whole_number());

    auto client_options = [&](CLI::App* sub) {
        sub->add_option("--server", c->server, "the service's URL")->capture_default_str();
        sub->add_option("--token-file", c->token_file,
                        "send Authorization: Bearer <first line of this file>");
    };
    c->submit =
        app.add_subcommand("submit", "submit a tuning job to a `tuner serve` (the tuner's flags)");
    client_options(c->submit);
    auto& j = c->job;
    c->submit->add_option(app::job_flag("controller"), j.controller,
                          controller_names_text() + " (required)");
    c->submit->add_option(app::job_flag("algo"), j.algo, "optimiser name (default pso)");
    c->submit->add_option(app::job_flag("scenario"), j.scenario,
                          "a local scenario file (sent inline) or a shipped scenario's name");
    c->submit->add_option(app::job_flag("seed"), j.seed, "random seed (default 1)");
    c->submit->add_option(app::job_flag("max_evals"), j.max_evals, "evaluation budget");
    c->submit->add_option(app::job_flag("time_limit"), j.time_limit,
                          "seconds after which no new evaluation starts");
    c->submit->add_option(app::job_flag("target"), j.target,
                          "stop at the first cost at or below this");
    c->submit->add_option(app::job_flag("swarm"), j.swarm, "PSO swarm size");
    c->submit->add_option(app::job_flag("iterations"), j.iterations, "PSO iterations");
    c->submit->add_option(app::job_flag("bounds"), j.bounds,
                          "override the tuning box, e.g. c=1:10,k1=0.1:20");
    c->submit->add_flag("--wait", c->wait,
                        "wait for the job and print its result (the object `tuner --json` prints)");

    c->status = app.add_subcommand("status", "show one job, or the jobs, of a `tuner serve`");
    client_options(c->status);
    c->status->add_option("ID", c->job_id, "job id (none: list the jobs)");
    c->status->add_option("--status", c->status_filter, "list only jobs with this status");
    c->status->add_option("--limit", c->limit, "list at most this many jobs");

    c->fetch = app.add_subcommand(
        "fetch", "print a finished job's result (as `tuner --json`) and write its history");
    client_options(c->fetch);
    c->fetch->add_option("ID", c->job_id, "job id")->required();
    c->fetch->add_option("--history", c->history_path,
                         "write the convergence history (CSV, or JSON for *.json)");
    c->fetch->add_flag("--wait", c->wait, "wait for the job to end first");
    for (CLI::App* sub : {c->submit, c->status, c->fetch}) app::reject_empty_values(*sub);
    c->serve->get_option("--port")->check(app::whole_number());
    c->serve->get_option("--workers")->check(app::whole_number());
    c->serve->get_option("--queue-limit")->check(app::whole_number());
    app::reject_empty_values(*c->serve);
    return c;
}

}  // namespace pendulum::serve
