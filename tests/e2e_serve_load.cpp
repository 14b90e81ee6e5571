// Load tests of `tuner serve` on loopback, bounded in count and time: 200 submissions at once from
// 8 client threads (each accepted or refused with 429, none lost, ids unique), status polls, and
// 50 SSE clients at once. Prints submissions/s, polls/s and p99 latencies.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <set>

#include "serve/serve_harness.hpp"

using nlohmann::json;
using namespace serve_test;

namespace {

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
    return v[std::min(i, v.size() - 1)];
}

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

}  // namespace

TEST(ServeLoad, TwoHundredSubmissionsFromEightThreadsThenPolls) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--workers", "1", "--queue-limit", "50"});
    constexpr int kThreads = 8, kPerThread = 25;
    std::mutex m;
    std::vector<std::int64_t> accepted;
    std::vector<double> latencies;
    std::atomic<int> refused{0}, other{0};
    const auto t0 = Clock::now();
    std::vector<std::thread> threads;
    for (int t = 0; t < kThreads; ++t) {
        threads.emplace_back([&, t] {
            Client c(server.port());
            for (int i = 0; i < kPerThread; ++i) {
                const json body = {
                    {"controller", "stsmc"}, {"seed", t * 100 + i}, {"max_evals", 60}};
                const auto s = Clock::now();
                const auto r = c.post("/v1/jobs", body);
                const double ms = ms_since(s);
                std::lock_guard lk(m);
                latencies.push_back(ms);
                if (r.status == 201)
                    accepted.push_back(r.json()["id"].get<std::int64_t>());
                else if (r.status == 429)
                    ++refused;
                else
                    ++other;
            }
        });
    }
    for (auto& th : threads) th.join();
    const double submit_s = ms_since(t0) / 1000;
    EXPECT_EQ(other.load(), 0);
    EXPECT_EQ(static_cast<int>(accepted.size()) + refused.load(), kThreads * kPerThread);
    EXPECT_GE(accepted.size(), 50u);  // at least the queue's worth
    EXPECT_EQ(std::set<std::int64_t>(accepted.begin(), accepted.end()).size(), accepted.size())
        << "ids not unique";

    // None lost: every accepted id is in the store, and nothing else is.
    Client c(server.port());
    const json list = c.get("/v1/jobs?limit=1000").json();
    std::set<std::int64_t> stored;
    for (const auto& j : list["jobs"]) stored.insert(j["id"].get<std::int64_t>());
    EXPECT_EQ(stored, std::set<std::int64_t>(accepted.begin(), accepted.end()));

    // Status polls from 8 threads for ~2 s while the workers run the queue.
    std::vector<double> poll_lat;
    std::atomic<int> polls{0}, bad_polls{0};
    const auto p0 = Clock::now();
    threads.clear();
    for (int t = 0; t < kThreads; ++t) {
        threads.emplace_back([&, t] {
            Client pc(server.port());
            std::vector<double> mine;
            for (int i = 0; ms_since(p0) < 2000 && i < 20000; ++i) {
                const auto id = accepted[static_cast<std::size_t>(t * 7 + i) % accepted.size()];
                const auto s = Clock::now();
                const auto r = pc.get("/v1/jobs/" + std::to_string(id));
                mine.push_back(ms_since(s));
                if (r.status != 200) ++bad_polls;
                ++polls;
            }
            std::lock_guard lk(m);
            poll_lat.insert(poll_lat.end(), mine.begin(), mine.end());
        });
    }
    for (auto& th : threads) th.join();
    const double poll_s = ms_since(p0) / 1000;
    EXPECT_EQ(bad_polls.load(), 0);
    std::printf(
        "[ load ] %d submissions from %d threads in %.3f s: %.0f submissions/s, p50 %.2f ms, p99 "
        "%.2f ms, "
        "max %.2f ms; %zu accepted, %d refused with 429\n",
        kThreads * kPerThread, kThreads, submit_s, kThreads * kPerThread / submit_s,
        percentile(latencies, 0.5), percentile(latencies, 0.99), percentile(latencies, 1.0),
        accepted.size(), refused.load());
    std::printf(
        "[ load ] %d status polls from %d threads in %.3f s (workers busy): %.0f polls/s, p50 %.2f "
        "ms, p99 %.2f ms, "
        "max %.2f ms\n",
        polls.load(), kThreads, poll_s, polls.load() / poll_s, percentile(poll_lat, 0.5),
        percentile(poll_lat, 0.99), percentile(poll_lat, 1.0));
    std::fflush(stdout);
    EXPECT_EQ(server.stop(), 0);
}

TEST(ServeLoad, FiftySseClientsAtOnce) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--workers", "1"});
    Client c(server.port());
    // A job long enough for every client to connect while it runs (each iteration is one event).
    const auto r = c.post(
        "/v1/jobs",
        json{{"controller", "stsmc"}, {"max_evals", 900}, {"swarm", 10}, {"scenario", "tracking"}});
    ASSERT_EQ(r.status, 201);
    const auto id = r.json()["id"].get<std::int64_t>();
    constexpr int kClients = 50;
    std::vector<std::string> streams(kClients);
    std::vector<std::thread> threads;
    std::atomic<int> connected{0};
    for (int i = 0; i < kClients; ++i) {
        threads.emplace_back([&, i] {
            Client sse(server.port());
            sse.raw().set_read_timeout(scaled_seconds(60));
            ++connected;
            sse.raw().Get("/v1/jobs/" + std::to_string(id) + "/events",
                          sse.headers("text/event-stream"), [&](const char* data, std::size_t n) {
                              streams[static_cast<std::size_t>(i)].append(data, n);
                              return true;
                          });
        });
    }
    for (auto& t : threads) t.join();
    const json job = c.wait_job(id);
    ASSERT_EQ(job.value("status", ""), "done");
    const auto rows = c.get("/v1/jobs/" + std::to_string(id) + "/history", "application/json")
                          .json()["rows"]
                          .size();
    EXPECT_EQ(rows, 90u);
    int complete = 0;
    for (const auto& s : streams) {
        std::size_t progress = 0;
        for (std::size_t p = 0; (p = s.find("event: progress\n", p)) != std::string::npos; ++p)
            ++progress;
        EXPECT_EQ(progress, rows);
        if (s.find("event: end\ndata: {\"status\":\"done\"}") != std::string::npos) ++complete;
    }
    EXPECT_EQ(complete, kClients);
    std::printf(
        "[ load ] %d SSE clients at once on job %lld: each got all %zu progress events and the "
        "end\n",
        kClients, static_cast<long long>(id), rows);
    EXPECT_EQ(c.get("/v1/health").status, 200);
    EXPECT_EQ(server.stop(), 0);
}

TEST(ServeLoad, TwoHundredAcceptedSubmissions) {
    // The same burst with room for every job: the cost of an accepted submission (validation, one
    // SQLite transaction) rather than of a refusal.
    TempDir tmp;
    Server server(tmp.dir,
                  {"--db", tmp.path("jobs.db"), "--workers", "1", "--queue-limit", "1000"});
    constexpr int kThreads = 8, kPerThread = 25;
    std::mutex m;
    std::vector<double> latencies;
    std::set<std::int64_t> ids;
    const auto t0 = Clock::now();
    std::vector<std::thread> threads;
    for (int t = 0; t < kThreads; ++t) {
        threads.emplace_back([&, t] {
            Client c(server.port());
            for (int i = 0; i < kPerThread; ++i) {
                const auto s = Clock::now();
                const auto r =
                    c.post("/v1/jobs",
                           json{{"controller", "smc"}, {"seed", t * 100 + i}, {"max_evals", 60}});
                const double ms = ms_since(s);
                std::lock_guard lk(m);
                latencies.push_back(ms);
                EXPECT_EQ(r.status, 201) << r.body;
                if (r.status == 201) ids.insert(r.json()["id"].get<std::int64_t>());
            }
        });
    }
    for (auto& th : threads) th.join();
    const double secs = ms_since(t0) / 1000;
    EXPECT_EQ(ids.size(), static_cast<std::size_t>(kThreads * kPerThread));
    Client c(server.port());
    EXPECT_EQ(c.get("/v1/jobs?limit=1000").json()["jobs"].size(), ids.size());
    std::printf(
        "[ load ] %d accepted submissions from %d threads in %.3f s: %.0f submissions/s, p50 %.2f "
        "ms, p99 %.2f ms, "
        "max %.2f ms\n",
        kThreads * kPerThread, kThreads, secs, kThreads * kPerThread / secs,
        percentile(latencies, 0.5), percentile(latencies, 0.99), percentile(latencies, 1.0));
    std::fflush(stdout);
    EXPECT_EQ(server.stop(), 0);
}
