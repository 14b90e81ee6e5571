// The event streams (Server-Sent Events): GET /v1/jobs/ID/events (one job) and GET /v1/events
// (every live job, multiplexed).
#include <fmt/format.h>

#include <chrono>
#include <map>
#include <memory>

#include "apps/service/routes.hpp"

namespace pendulum::serve {

namespace {

// One more open stream, or a 503 sent when --http-threads' share for streams is taken.
bool take_stream_slot(RouteContext& ctx, httplib::Response& res) {
    if (ctx.sse_clients.fetch_add(1) >= ctx.max_sse) {
        ctx.sse_clients.fetch_sub(1);
        send_error(res, 503, "", "too many event streams open; try again later");
        return false;
    }
    return true;
}

// A job's rows from `next` on, whether it ended and its status, under its lock.
struct LiveSnapshot {
    std::vector<opt::HistoryRow> rows;
    bool ended = false;
    std::string status;
};
LiveSnapshot snapshot(LiveJob& live, std::size_t next) {
    std::lock_guard lk(live.m);
    return {{live.rows.begin() + static_cast<std::ptrdiff_t>(next), live.rows.end()},
            live.ended,
            live.status};
}

// An ended job (or one left from before a restart): its stored history, then the end.
std::string stored_events(RouteContext& ctx, const JobRecord& rec) {
    auto now = ctx.store.get(rec.id);
    if (now) ctx.service.overlay(*now);
    std::string body;
    std::size_t i = 0;
    for (const auto& row : ctx.store.history(rec.id))
        body += sse_event("progress", row_json(row), i++);
    return body + sse_event("end", ojson{{"status", now ? now->status : rec.status}});
}

void job_events(RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
    const auto rec = find_job(ctx, req, res);
    if (!rec) return;
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    auto live = ctx.service.live(rec->id);
    if (!live) return res.set_content(stored_events(ctx, *rec), "text/event-stream");
    if (!take_stream_slot(ctx, res)) return;
    auto next = std::make_shared<std::size_t>(0);
    res.set_chunked_content_provider(
        "text/event-stream",
        [live, next, &service = ctx.service](std::size_t, httplib::DataSink& sink) {
            {
                std::unique_lock lk(live->m);
                live->cv.wait_for(lk, std::chrono::seconds(1),
                                  [&] { return live->rows.size() > *next || live->ended; });
            }
            const LiveSnapshot now = snapshot(*live, *next);
            std::string out;
            for (const auto& row : now.rows) out += sse_event("progress", row_json(row), (*next)++);
            if (now.ended) out += sse_event("end", ojson{{"status", now.status}});
            if (out.empty()) out = ": keep-alive\n\n";
            if (!sink.write(out.data(), out.size())) return false;
            if (now.ended || service.stopping()) sink.done();
            return true;
        },
        [&sse = ctx.sse_clients](bool) { sse.fetch_sub(1); });
}

// The multiplexed stream's state: where each live job's rows stand, and the change counter seen.
struct Cursor {
    std::shared_ptr<LiveJob> live;
    std::size_t next = 0;
    std::string status;
};
struct Mux {
    std::map<std::int64_t, Cursor> jobs;
    std::uint64_t seen = 0;
    bool first = true;
};

// What happened since the last call, as events: a status change, new rows, an end (the job
// then leaves the stream).
std::string mux_events(Mux& mux, Service& service) {
    for (auto& [id, live] : service.live_jobs())
        if (!mux.jobs.count(id)) mux.jobs[id] = Cursor{live, 0, ""};
    std::string out;
    for (auto it = mux.jobs.begin(); it != mux.jobs.end();) {
        const std::int64_t id = it->first;
        Cursor& c = it->second;
        const LiveSnapshot now = snapshot(*c.live, c.next);
        if (!now.ended && now.status != c.status)
            out += sse_event("status", ojson{{"job", id}, {"status", now.status}});
        c.status = now.status;
        for (const auto& row : now.rows) {
            ojson j = ojson{{"job", id}, {"index", c.next++}};
            j.update(row_json(row));
            out += sse_event("progress", j);
        }
        if (now.ended) {
            out += sse_event("end", ojson{{"job", id}, {"status", now.status}});
            it = mux.jobs.erase(it);
        } else {
            ++it;
        }
    }
    return out;
}

// Every live job's progress on one stream (a browser opens at most six connections to a
// server: one stream per job froze the dashboard at six live jobs). Each event names its job:
//   event: status    data: {"job": ID, "status": "queued" | "running"}
//   event: progress  data: {"job": ID, "index": N, iteration, evaluations, ...}  (N from 0)
//   event: end       data: {"job": ID, "status": final status}
// A job that is live when the stream opens comes with all its rows so far; a job that ended
// before is not on it (its history is at /v1/jobs/ID/history).
void all_events(RouteContext& ctx, httplib::Response& res) {
    if (!take_stream_slot(ctx, res)) return;
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    auto mux = std::make_shared<Mux>();
    res.set_chunked_content_provider(
        "text/event-stream",
        [mux, &service = ctx.service](std::size_t, httplib::DataSink& sink) {
            // The version before the snapshot: a change during it wakes the next.
            mux->seen =
                service.wait_change(mux->seen, std::chrono::milliseconds(mux->first ? 0 : 1000));
            mux->first = false;
            std::string out = mux_events(*mux, service);
            if (out.empty()) out = ": keep-alive\n\n";
            if (!sink.write(out.data(), out.size())) return false;
            if (service.stopping()) sink.done();
            return true;
        },
        [&sse = ctx.sse_clients](bool) { sse.fetch_sub(1); });
}

}  // namespace

void add_event_routes(RouteContext& ctx) {
    ctx.svr.Get(R"(/v1/jobs/(\d+)/events)",
                guarded(ctx, [&ctx](const httplib::Request& req, httplib::Response& res) {
                    job_events(ctx, req, res);
                }));
    ctx.svr.Get("/v1/events", guarded(ctx, [&ctx](const httplib::Request&, httplib::Response& res) {
                    all_events(ctx, res);
                }));
}

}  // namespace pendulum::serve
