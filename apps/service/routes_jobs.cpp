// The jobs: POST /v1/jobs, GET /v1/jobs, GET /v1/jobs/ID, GET /v1/jobs/ID/history,
// GET /v1/jobs/ID/response, POST /v1/jobs/ID/cancel.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "apps/common/app_common.hpp"
#include "apps/service/routes.hpp"
#include "core/errors.hpp"
#include "core/json_reader.hpp"
#include "core/simulator.hpp"
#include "optimizers/history.hpp"
#include "optimizers/pagmo_loader.hpp"

namespace pendulum::serve {

std::variant<ListQuery, Refusal> parse_list_query(const httplib::Request& req) {
    ListQuery q;
    q.status = req.get_param_value("status");
    if (!q.status.empty() && !is_status(q.status))
        return Refusal{400, "status",
                       fmt::format("status: must be one of queued, running, done, failed, "
                                   "cancelled, interrupted; got '{}'",
                                   q.status)};
    if (req.has_param("limit")) {
        const auto v = parse_id(req.get_param_value("limit"));
        if (!v || *v < 1 || *v > 1000)
            return Refusal{400, "limit", "limit: must be an integer in 1..1000"};
        q.limit = static_cast<std::size_t>(*v);
    }
    if (req.has_param("before")) {
        const auto v = parse_id(req.get_param_value("before"));
        if (!v || req.get_param_value("before").empty())
            return Refusal{400, "before", "before: must be a job id (the next_before of a page)"};
        q.before = *v;
    }
    return q;
}

namespace {

void submit_job(RouteContext& ctx, httplib::Response& res, const std::string& text) {
    ojson body;
    try {
        body = parse_strict_json(text, "body", kMaxRequestNesting);
    } catch (const InputError& e) {
        return send_error(res, 400, "body", e.what());
    }
    try {
        const ojson j = ctx.service.submit(body);
        res.set_header("Location", fmt::format("/v1/jobs/{}", j["id"].get<std::int64_t>()));
        send_json(res, 201, j);
    } catch (const RequestError& e) {
        if (e.status == 429) res.set_header("Retry-After", "1");
        send_error(res, e.status, e.field, e.message);
    } catch (const opt::PluginError& e) {
        // A valid request this server cannot run: its pagmo plug-in is missing or broken (an
        // install problem of the server's, said as such, naming the field that needs it).
        send_error(res, 501, "algo", e.what());
    }
}

void list_jobs(RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
    const auto parsed = parse_list_query(req);
    if (const auto* r = std::get_if<Refusal>(&parsed))
        return send_error(res, r->status, r->field, r->message);
    const auto& q = std::get<ListQuery>(parsed);
    // Summaries only: an inline scenario or a result can be megabytes each.
    auto rows = ctx.store.summaries(q.status, q.limit + 1, q.before);
    const bool more = rows.size() > q.limit;
    if (more) rows.resize(q.limit);
    ojson jobs = ojson::array();
    for (auto& r : rows) {
        ctx.service.overlay(r);
        if (!q.status.empty() && r.status != q.status) continue;  // its end came since
        jobs.push_back(summary_json(r));
    }
    send_json(res, 200,
              ojson{{"jobs", std::move(jobs)},
                    {"next_before", more ? ojson(rows.back().id) : ojson(nullptr)}});
}

void job_history(RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
    const auto rec = find_job(ctx, req, res);
    if (!rec) return;
    opt::Result r;
    r.algorithm = rec->algorithm;
    gain_names_of(rec->request, r.names);
    r.history = ctx.store.history(rec->id);
    if (!r.history.empty()) r.best_x = r.history.back().best_x;
    const std::string format = req.get_param_value("format");
    const bool json =
        format == "json" ||
        (format.empty() && req.get_header_value("Accept").find("json") != std::string::npos);
    if (!format.empty() && format != "json" && format != "csv")
        return send_error(res, 400, "format", "format: must be csv or json");
    if (json)
        res.set_content(opt::history_json(r), "application/json");
    else
        res.set_content(opt::history_csv(r), "text/csv");
}

// The best gains' response on the job's scenario (nominal plant) and their metrics: what the
// dashboard draws once a job has ended. At most kResponsePoints samples (every k-th, the last one
// kept). 409 {error, field: "id"} while the job has no best gains.
constexpr std::size_t kResponsePoints = 1000;

void job_response(RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
    const auto rec = find_job(ctx, req, res);
    if (!rec) return;
    std::vector<double> gains = rec->best_gains;
    if (rec->result && rec->result->contains("best_gains") &&
        (*rec->result)["best_gains"].is_array())
        gains = (*rec->result)["best_gains"].get<std::vector<double>>();
    if (gains.empty())
        return send_error(
            res, 409, "id",
            fmt::format("id: job {} has no best gains yet ({})", rec->id, rec->status));
    JobRequest jr;
    try {
        jr = parse_job_request(rec->request, ctx.scenario_dir);
    } catch (const RequestError& e) {
        // A stored request the server can no longer read (a shipped scenario since removed).
        return send_error(res, 409, e.field, e.message);
    }
    const Scenario& sc = jr.tune.scenario;
    const ControllerKind c = jr.tune.controller;
    const ScenarioEvaluation ev = evaluate_scenario(sc, c, gains);
    std::vector<TrajectorySample> samples;
    (void)rollout(sc, c, gains, sc.plant, &samples);
    const std::size_t stride =
        std::max<std::size_t>(1, (samples.size() + kResponsePoints - 1) / kResponsePoints);
    ojson t = ojson::array(), theta = ojson::array(), theta_d = ojson::array(), u = ojson::array();
    for (std::size_t i = 0; i < samples.size(); i += stride) {
        const bool last_step = i + stride >= samples.size();
        const auto& s = samples[last_step ? samples.size() - 1 : i];
        t.push_back(s.t);
        theta.push_back(std::isfinite(s.theta) ? ojson(s.theta) : ojson(nullptr));
        theta_d.push_back(s.theta_ref);
        u.push_back(std::isfinite(s.u) ? ojson(s.u) : ojson(nullptr));
        if (last_step) break;
    }
    const auto& info = controller_info(c);
    send_json(res, 200,
              ojson{{"id", rec->id},
                    {"status", rec->status},
                    {"controller", std::string(controller_name(c))},
                    {"scenario", sc.name},
                    {"gain_names", info.gain_names},
                    {"gains", gains},
                    {"cost", app::optional_number(ev.cost)},
                    {"cost_name", app::cost_expression(sc)},
                    {"diverged", ev.diverged},
                    {"metrics", ev.metrics ? app::metrics_json(*ev.metrics) : ojson(nullptr)},
                    {"t", std::move(t)},
                    {"theta", std::move(theta)},
                    {"theta_d", std::move(theta_d)},
                    {"u", std::move(u)}});
}

void cancel_job(RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
    const auto rec = find_job(ctx, req, res);
    if (!rec) return;
    const auto status = ctx.service.cancel(rec->id);
    if (!status) {
        auto now = ctx.store.get(rec->id);
        if (now) ctx.service.overlay(*now);
        return send_error(res, 409, "id",
                          fmt::format("id: job {} has already ended ({})", rec->id,
                                      now ? now->status : rec->status));
    }
    send_json(res, 202, ojson{{"id", rec->id}, {"status", *status}, {"cancel_requested", true}});
}

}  // namespace

void add_job_routes(RouteContext& ctx) {
    post_route(ctx, "/v1/jobs",
               [&ctx](const httplib::Request&, httplib::Response& res, const std::string& text) {
                   submit_job(ctx, res, text);
               });
    ctx.svr.Get("/v1/jobs",
                guarded(ctx, [&ctx](const httplib::Request& req, httplib::Response& res) {
                    list_jobs(ctx, req, res);
                }));
    ctx.svr.Get(R"(/v1/jobs/(\d+))",
                guarded(ctx, [&ctx](const httplib::Request& req, httplib::Response& res) {
                    if (const auto rec = find_job(ctx, req, res))
                        send_json(res, 200, job_json(*rec, true));
                }));
    ctx.svr.Get(R"(/v1/jobs/(\d+)/history)",
                guarded(ctx, [&ctx](const httplib::Request& req, httplib::Response& res) {
                    job_history(ctx, req, res);
                }));
    ctx.svr.Get(R"(/v1/jobs/(\d+)/response)",
                guarded(ctx, [&ctx](const httplib::Request& req, httplib::Response& res) {
                    job_response(ctx, req, res);
                }));
    post_route(ctx, R"(/v1/jobs/(\d+)/cancel)",
               [&ctx](const httplib::Request& req, httplib::Response& res, const std::string&) {
                   cancel_job(ctx, req, res);
               });
}

}  // namespace pendulum::serve
