// `tuner serve` against large stored jobs, a failing job store and many live jobs (the
// reliability issue, items 7, 12 and 13): the job list is a page of summaries, a store failure
// ends a job as failed (recorded once the disk has room, or found interrupted at the next start),
// and one event stream carries every live job.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/resource.h>

#include <chrono>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "serve/serve_harness.hpp"

using namespace serve_test;
using Json = nlohmann::json;

namespace {

// The job's row as the database file has it, read by a connection of the test's own:
// "status|error", or "" when there is none.
std::string stored(const std::string& db_path, std::int64_t id) {
    sqlite3* db = nullptr;
    std::string out;
    if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
        sqlite3_busy_timeout(db, 2000);
        sqlite3_stmt* s = nullptr;
        if (sqlite3_prepare_v2(db, "SELECT status, error FROM jobs WHERE id = ?", -1, &s,
                               nullptr) == SQLITE_OK) {
            sqlite3_bind_int64(s, 1, id);
            if (sqlite3_step(s) == SQLITE_ROW)
                out = fmt::format("{}|{}", reinterpret_cast<const char*>(sqlite3_column_text(s, 0)),
                                  reinterpret_cast<const char*>(sqlite3_column_text(s, 1)));
        }
        sqlite3_finalize(s);
    }
    sqlite3_close(db);
    return out;
}

std::int64_t submit(Client& c, const Json& body) {
    const auto r = c.post("/v1/jobs", body);
    EXPECT_EQ(r.status, 201) << r.body;
    return r.status == 201 ? r.json()["id"].get<std::int64_t>() : -1;
}

void wait_status(Client& c, std::int64_t id, const std::string& status) {
    for (int i = 0; i < 1000; ++i) {
        if (c.get("/v1/jobs/" + std::to_string(id)).json().value("status", "") == status) return;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
}

// Minutes of work (under the default --max-job-work), cancelled by each test. The time limit is
// only a backstop, an hour: at 60 s it ran out under TSan on a loaded machine while the first
// test was still submitting, and a queued job took the worker.
// hardware-robust: no optimum on a corner of the box, so no run of repeated points that the
// session answers without simulating (docs/optimisation.md §9a); the job stays long.
const Json kLongJob = {{"controller", "stsmc"},
                       {"scenario", "hardware-robust"},
                       {"max_evals", 1000000},
                       {"time_limit", 3600}};

}  // namespace

// Item 7: 20 stored jobs with 0.8 MB inline scenarios. The list answers with summaries (the
// scenario by name, no result), in pages that visit every job once, newest first; the job
// itself still has its scenario whole.
TEST(ServeStore, TheJobListIsPagedSummariesWithoutScenarioBodies) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--workers", "1"});
    Client c(server.port());
    std::vector<std::int64_t> ids;
    ids.push_back(submit(c, kLongJob));  // holds the one worker: the others stay queued
    wait_status(c, ids[0], "running");
    const std::string description(800000, 'x');
    const Json big = {{"controller", "stsmc"},
                      {"max_evals", 300},
                      {"scenario",
                       {{"name", "big"},
                        {"description", description},
                        {"reference", {{"kind", "step"}, {"value", 0.5}}},
                        {"horizon", 1},
                        {"dt", 0.001}}}};
    for (int i = 0; i < 20; ++i) {
        ids.push_back(submit(c, big));
        ASSERT_EQ(c.post("/v1/jobs/" + std::to_string(ids.back()) + "/cancel", std::string())
                      .json()
                      .value("status", ""),
                  "cancelled");
    }
    ASSERT_EQ(c.post("/v1/jobs/" + std::to_string(ids[0]) + "/cancel", std::string()).status, 202);
    c.wait_job(ids[0]);

    const auto first = c.get("/v1/jobs?limit=20");
    ASSERT_EQ(first.status, 200);
    EXPECT_LT(first.body.size(), 64u * 1024) << "a page of 20 summaries is not 20 scenarios";
    const Json page = first.json();
    ASSERT_EQ(page["jobs"].size(), 20u);
    for (const auto& j : page["jobs"]) {
        EXPECT_EQ(j["status"], "cancelled");
        EXPECT_EQ(j["request"]["scenario"], Json({{"name", "big"}, {"inline", true}}));
        EXPECT_EQ(j["request"]["controller"], "stsmc");
        EXPECT_EQ(j["request"]["max_evals"], 300);
        EXPECT_FALSE(j.contains("result"));
    }
    // Pages of 7: newest first, every job once, then no next page.
    std::vector<std::int64_t> seen;
    std::string next = "/v1/jobs?limit=7";
    for (int pages = 0; pages < 10 && !next.empty(); ++pages) {
        const Json p = c.get(next).json();
        for (const auto& j : p["jobs"]) seen.push_back(j["id"].get<std::int64_t>());
        next = p["next_before"].is_null() ? ""
                                          : fmt::format("/v1/jobs?limit=7&before={}",
                                                        p["next_before"].get<std::int64_t>());
    }
    EXPECT_EQ(seen, std::vector<std::int64_t>(ids.rbegin(), ids.rend()));
    EXPECT_EQ(c.get("/v1/jobs?before=x").json().value("field", ""), "before");
    EXPECT_EQ(c.get("/v1/jobs?status=cancelled&limit=1000").json()["jobs"].size(), 21u);

    const Json whole = c.get("/v1/jobs/" + std::to_string(ids[5])).json();
    EXPECT_EQ(whole["request"]["scenario"]["description"].get<std::string>().size(), 800000u);
    EXPECT_EQ(server.stop(), 0);
}

// Item 12: the job store fails in the middle of a job (RLIMIT_FSIZE: the write-ahead log cannot
// grow, as on a full disk). The job ends failed with the store's error, and the API says so at
// once; once there is room again (the limit raised), its end is written to the database.
TEST(ServeStore, AStoreFailureEndsTheJobFailedAndItIsRecordedOnceThereIsRoom) {
    TempDir tmp;
    const std::string db = tmp.path("jobs.db");
    {
        Server init(tmp.dir, {"--db", db}, "init");  // the schema, written while there is room
        ASSERT_EQ(init.stop(), 0);
    }
    Server server(tmp.dir, {"--db", db, "--workers", "1"}, "full", 64 * 1024);
    Client c(server.port());
    const auto id = submit(c, Json{{"controller", "stsmc"}, {"max_evals", 30000}});
    ASSERT_GT(id, 0);
    const Json end = c.wait_job(id);
    ASSERT_EQ(end["status"], "failed") << end.dump();
    EXPECT_NE(end["error"].get<std::string>().find("could not be recorded"), std::string::npos)
        << end.dump();
    ASSERT_TRUE(end["result"].is_object()) << "the best-so-far is kept";
    EXPECT_LT(end["result"]["evaluations"].get<int>(), 30000) << "the job was stopped";
    const auto cancel = c.post("/v1/jobs/" + std::to_string(id) + "/cancel", std::string());
    EXPECT_EQ(cancel.status, 409);
    EXPECT_NE(cancel.body.find("(failed)"), std::string::npos) << cancel.body;
    const auto events = c.get("/v1/jobs/" + std::to_string(id) + "/events", "text/event-stream");
    EXPECT_NE(events.body.find("event: end\ndata: {\"status\":\"failed\"}"), std::string::npos)
        << events.body.substr(events.body.size() > 300 ? events.body.size() - 300 : 0);
    const auto list = c.get("/v1/jobs").json();
    ASSERT_EQ(list["jobs"].size(), 1u);
    EXPECT_EQ(list["jobs"][0]["status"], "failed");
    EXPECT_NE(stored(db, id).rfind("failed|", 0), 0u) << "the end reached the file: no test";

    const rlimit room{RLIM_INFINITY, RLIM_INFINITY};
    ASSERT_EQ(::prlimit(server.pid(), RLIMIT_FSIZE, &room, nullptr), 0);
    std::string row;
    for (int i = 0; i < 1000 && row.rfind("failed|", 0) != 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        row = stored(db, id);
    }
    EXPECT_EQ(row.rfind("failed|the job's progress could not be recorded", 0), 0u) << row;
    // and the store takes jobs again
    const auto next = submit(c, Json{{"controller", "stsmc"}, {"max_evals", 60}});
    EXPECT_EQ(c.wait_job(next)["status"], "done");
    EXPECT_EQ(server.stop(), 0);
}

// Item 12: the store is still full when the server stops: the job's end is lost, and the next
// start finds the job interrupted (an ended state: resumable with --resume, cancel answers 409).
TEST(ServeStore, AnEndTheStoreNeverTookIsInterruptedAtTheNextStart) {
    TempDir tmp;
    const std::string db = tmp.path("jobs.db");
    {
        Server init(tmp.dir, {"--db", db}, "init");
        ASSERT_EQ(init.stop(), 0);
    }
    std::int64_t id = 0;
    {
        Server server(tmp.dir, {"--db", db, "--workers", "1"}, "full", 64 * 1024);
        Client c(server.port());
        id = submit(c, Json{{"controller", "stsmc"}, {"max_evals", 30000}});
        ASSERT_EQ(c.wait_job(id)["status"], "failed");
        EXPECT_EQ(server.stop(), 0);
        EXPECT_NE(server.stderr_text().find("could not be recorded in the job store"),
                  std::string::npos)
            << server.stderr_text();
    }
    Server again(tmp.dir, {"--db", db}, "again");
    Client c(again.port());
    const Json j = c.get("/v1/jobs/" + std::to_string(id)).json();
    EXPECT_EQ(j["status"], "interrupted") << j.dump();
    EXPECT_EQ(c.post("/v1/jobs/" + std::to_string(id) + "/cancel", std::string()).status, 409);
    EXPECT_EQ(again.stop(), 0);
}

// Item 13: one stream (/v1/events) carries every live job: each job's rows in order from index
// 0, one per PSO iteration (300 evaluations of 30: 10 rows, 30 evaluations apart), then its end.
TEST(ServeStore, OneEventStreamCarriesEveryLiveJob) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--workers", "1"});
    Client c(server.port());
    const auto blocker = submit(c, kLongJob);
    ASSERT_GT(blocker, 0);
    wait_status(c, blocker, "running");
    std::vector<std::int64_t> ids;
    for (int seed = 1; seed <= 4; ++seed)
        ids.push_back(submit(c, Json{{"controller", "stsmc"}, {"max_evals", 300}, {"seed", seed}}));

    // The stream, read until every job on it has ended.
    std::map<std::int64_t, std::vector<Json>> rows;
    std::map<std::int64_t, std::string> ends, first_status;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(e2e::scaled_timeout(60));
    std::thread reader([&] {
        Client sc(server.port());
        std::string buf;
        sc.raw().Get(
            "/v1/events", sc.headers("text/event-stream"), [&](const char* data, std::size_t n) {
                if (std::chrono::steady_clock::now() > deadline) return false;
                buf.append(data, n);
                for (std::size_t cut; (cut = buf.find("\n\n")) != std::string::npos;) {
                    const std::string block = buf.substr(0, cut);
                    buf.erase(0, cut + 2);
                    const auto ev = block.find("event: "), da = block.find("data: ");
                    if (ev == std::string::npos || da == std::string::npos) continue;
                    const std::string event = block.substr(ev + 7, block.find('\n', ev) - ev - 7);
                    const Json d = Json::parse(block.substr(da + 6), nullptr, false);
                    const auto job = d.value("job", std::int64_t{-1});
                    if (event == "progress") rows[job].push_back(d);
                    if (event == "status" && !first_status.count(job))
                        first_status[job] = d.value("status", "");
                    if (event == "end") ends[job] = d.value("status", "");
                }
                return ends.size() < ids.size() + 1;
            });
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    EXPECT_EQ(c.post("/v1/jobs/" + std::to_string(blocker) + "/cancel", std::string()).status, 202);
    reader.join();

    EXPECT_EQ(ends[blocker], "cancelled");
    for (const auto id : ids) {
        SCOPED_TRACE(fmt::format("job {}", id));
        EXPECT_EQ(first_status[id], "queued");
        EXPECT_EQ(ends[id], "done");
        ASSERT_EQ(rows[id].size(), 10u);
        for (std::size_t i = 0; i < rows[id].size(); ++i) {
            EXPECT_EQ(rows[id][i]["index"], i);
            EXPECT_EQ(rows[id][i]["evaluations"], 30 * (i + 1));
        }
        EXPECT_EQ(rows[id].back()["best_cost"],
                  c.get("/v1/jobs/" + std::to_string(id)).json()["result"]["best_cost"]);
    }
    EXPECT_EQ(server.stop(), 0);
}
