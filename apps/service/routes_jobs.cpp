// The jobs: POST /v1/jobs, GET /v1/jobs, GET /v1/jobs/ID, GET /v1/jobs/ID/history,
// POST /v1/jobs/ID/cancel.
#include <fmt/format.h>

#include <limits>

#include "apps/service/routes.hpp"
#include "core/errors.hpp"
#include "core/json_reader.hpp"
#include "optimizers/history.hpp"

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
    post_route(ctx, R"(/v1/jobs/(\d+)/cancel)",
               [&ctx](const httplib::Request& req, httplib::Response& res, const std::string&) {
                   cancel_job(ctx, req, res);
               });
}

}  // namespace pendulum::serve
