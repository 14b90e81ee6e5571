// End-to-end tests of `tuner serve` and its clients (`submit`, `status`, `fetch`): the API, the
// same result as `tuner --json`, validation with the CLI's messages, the token, cancellation, SSE,
// and a kill -9 mid-job followed by a restart and --resume. Loopback only, small budgets.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <set>

#include "serve/serve_harness.hpp"

using nlohmann::json;
using namespace serve_test;

namespace {

std::string source(const std::string& rel) { return std::string(TUNER_SOURCE_DIR) + "/" + rel; }

std::int64_t submit(Client& c, const json& body) {
    const auto r = c.post("/v1/jobs", body);
    EXPECT_EQ(r.status, 201) << r.body;
    return r.json().value("id", std::int64_t{-1});
}

// Waits until the job has at least `rows` history rows while running (≤ scaled timeout).
bool wait_progress(Client& c, std::int64_t id, std::uint64_t iterations, double timeout_s = 30) {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration<double>(e2e::scaled_timeout(timeout_s));
    while (std::chrono::steady_clock::now() < deadline) {
        const auto j = c.get("/v1/jobs/" + std::to_string(id)).json();
        if (j.is_object() && j["progress"]["iteration"].get<std::uint64_t>() >= iterations)
            return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
}

std::string sqlite_query(const std::string& db_path, const std::string& sql) {
    sqlite3* db = nullptr;
    std::string out;
    if (sqlite3_open(db_path.c_str(), &db) != SQLITE_OK) return "cannot open";
    sqlite3_exec(
        db, sql.c_str(),
        [](void* p, int n, char** v, char**) {
            auto& s = *static_cast<std::string*>(p);
            for (int i = 0; i < n; ++i)
                s += std::string(v[i] ? v[i] : "NULL") + (i + 1 < n ? "|" : "\n");
            return 0;
        },
        &out, nullptr);
    sqlite3_close(db);
    return out;
}

}  // namespace

TEST(Serve, ResultAndHistoryEqualTunerJson) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--workers", "2"});
    Client c(server.port());
    ASSERT_EQ(c.get("/v1/health").status, 200);

    struct Case {
        json body;
        std::vector<std::string> flags;
    };
    const std::string load_file = source("data/scenarios/paper-load.json");
    const std::vector<Case> cases = {
        {{{"controller", "stsmc"}, {"algo", "pso"}, {"seed", 5}, {"max_evals", 150}},
         {"--controller", "stsmc", "--algo", "pso", "--seed", "5", "--max-evals", "150"}},
        {{{"controller", "smc"},
          {"algo", "nlopt:LN_BOBYQA"},
          {"seed", 2},
          {"max_evals", 80},
          {"scenario", "tracking"}},
         {"--controller", "smc", "--algo", "nlopt:LN_BOBYQA", "--seed", "2", "--max-evals", "80",
          "--scenario", source("data/scenarios/tracking.json")}},
        // An inline scenario object (the file's text), a box override and swarm settings.
        {{{"controller", "astsmc"},
          {"algo", "pso:clerc"},
          {"seed", 9},
          {"max_evals", 120},
          {"swarm", 12},
          {"bounds", {{"c", {1, 10}}}},
          {"scenario", json::parse(slurp(load_file))}},
         {"--controller", "astsmc", "--algo", "pso:clerc", "--seed", "9", "--max-evals", "120",
          "--swarm", "12", "--bounds", "c=1:10", "--scenario", load_file}},
    };
    std::vector<std::int64_t> ids;
    for (const auto& k : cases) ids.push_back(submit(c, k.body));
    for (std::size_t i = 0; i < cases.size(); ++i) {
        const json job = c.wait_job(ids[i]);
        ASSERT_EQ(job.value("status", ""), "done") << job.dump();
        EXPECT_EQ(job["attempts"], 1);
        EXPECT_FALSE(job["started_at"].is_null());
        EXPECT_FALSE(job["finished_at"].is_null());
        EXPECT_EQ(job["progress"]["evaluations"], job["result"]["evaluations"]);

        TempDir out;
        auto flags = cases[i].flags;
        flags.insert(flags.end(), {"--json", "--history", out.path("h.csv")});
        int rc = 0;
        const json cli = json::parse(run_tuner(flags, &rc));
        ASSERT_EQ(rc, 0);
        EXPECT_EQ(comparable(job["result"]), comparable(cli)) << "case " << i;

        const auto hist = c.get(fmt::format("/v1/jobs/{}/history", ids[i]), "text/csv");
        ASSERT_EQ(hist.status, 200);
        EXPECT_EQ(e2e::csv_without_columns(hist.body, {"wall_time_s"}),
                  e2e::csv_without_columns(slurp(out.path("h.csv")), {"wall_time_s"}));
        const auto hj =
            c.get(fmt::format("/v1/jobs/{}/history", ids[i]), "application/json").json();
        ASSERT_TRUE(hj.is_object());
        EXPECT_EQ(hj["rows"].size(), std::count(hist.body.begin(), hist.body.end(), '\n') - 1);
    }

    // The client subcommands: submit --wait prints the same object; fetch writes the history.
    int rc = 0;
    const std::string printed = run_tuner({"submit", "--server", server.url(), "--controller",
                                           "stsmc", "--seed", "5", "--max-evals", "150", "--wait"},
                                          &rc);
    ASSERT_EQ(rc, 0) << printed;
    EXPECT_EQ(comparable(json::parse(printed)),
              comparable(c.get(fmt::format("/v1/jobs/{}", ids[0])).json()["result"]));
    const std::string hist_json = tmp.path("fetched.json");
    const json fetched = json::parse(run_tuner(
        {"fetch", "--server", server.url(), std::to_string(ids[0]), "--history", hist_json}, &rc));
    ASSERT_EQ(rc, 0);
    EXPECT_EQ(fetched["history"], hist_json);
    EXPECT_EQ(json::parse(slurp(hist_json))["columns"][4], "c");
    const json status =
        json::parse(run_tuner({"status", "--server", server.url(), std::to_string(ids[1])}, &rc));
    EXPECT_EQ(status["status"], "done");
    const json listed =
        json::parse(run_tuner({"status", "--server", server.url(), "--status", "done"}, &rc));
    EXPECT_EQ(listed["jobs"].size(), 4u);

    // A second server on the same port fails instead of sharing it.
    int second_rc = 0;
    const std::string second =
        run_tuner({"serve", "--port", std::to_string(server.port()), "--db", tmp.path("other.db")},
                  &second_rc);
    EXPECT_EQ(second_rc, 1) << second;
    EXPECT_NE(second.find("cannot listen on 127.0.0.1:" + std::to_string(server.port())),
              std::string::npos)
        << second;

    // /v1/algos, /v1/scenarios
    EXPECT_GE(c.get("/v1/algos").json()["algos"].size(), 3u);
    EXPECT_EQ(c.get("/v1/scenarios").json()["scenarios"].size(), 4u);
    EXPECT_EQ(server.stop(), 0);
}

// Issue 14: the service lists every law of the registry (names, gains and boxes as the issue
// states them) and tunes the new ones as `tuner` does.
TEST(Serve, ListsEveryControllerAndTunesTheNewLawsAsTheCliDoes) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--workers", "2"});
    Client c(server.port());
    const json listed = c.get("/v1/controllers").json()["controllers"];
    ASSERT_TRUE(listed.is_array());
    std::vector<std::string> names;
    for (const auto& x : listed) names.push_back(x["name"]);
    EXPECT_EQ(names,
              (std::vector<std::string>{"smc", "stsmc", "astsmc", "pid", "backstepping", "adrc"}));
    for (const auto& x : listed) {
        if (x["name"] == "pid") {
            EXPECT_EQ(x["gain_names"], json::parse(R"(["kp","ki","kd"])"));
            EXPECT_EQ(x["lower"], json::parse("[0, 0, 0]"));
            EXPECT_EQ(x["upper"], json::parse("[100, 200, 20]"));
        } else if (x["name"] == "backstepping") {
            EXPECT_EQ(x["gain_names"], json::parse(R"(["c1","c2"])"));
            EXPECT_EQ(x["lower"], json::parse("[0.1, 0.1]"));
            EXPECT_EQ(x["upper"], json::parse("[20, 50]"));
        } else if (x["name"] == "adrc") {
            EXPECT_EQ(x["gain_names"], json::parse(R"(["wc","wo"])"));
            EXPECT_EQ(x["lower"], json::parse("[1, 5]"));
            EXPECT_EQ(x["upper"], json::parse("[60, 400]"));
        }
    }
    for (const char* law : {"pid", "backstepping", "adrc"}) {
        SCOPED_TRACE(law);
        const std::int64_t id =
            submit(c, {{"controller", law}, {"algo", "pso"}, {"seed", 4}, {"max_evals", 60}});
        const json job = c.wait_job(id);
        ASSERT_EQ(job.value("status", ""), "done") << job.dump();
        int rc = 0;
        const json cli = json::parse(run_tuner(
            {"--controller", law, "--algo", "pso", "--seed", "4", "--max-evals", "60", "--json"},
            &rc));
        ASSERT_EQ(rc, 0);
        EXPECT_EQ(comparable(job["result"]), comparable(cli));
    }
    EXPECT_EQ(server.stop(), 0);
}

TEST(Serve, BadRequestsGetTheRight4xxAndNameTheField) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db")});
    Client c(server.port());
    struct Bad {
        std::string body;
        int status;
        std::string field;
        std::string message_part;
    };
    const std::vector<Bad> bad = {
        {"{\"controller\": \"stsmc\",", 400, "body", "invalid JSON"},
        {"[1,2]", 400, "", "must be a JSON object"},
        {"", 400, "body", "invalid JSON"},
        {std::string(200000, '['), 400, "body", "nested deeper than 64 levels"},
        {"{\"controller\":\"stsmc\",\"scenario\":" + std::string(5000, '[') +
             std::string(5000, ']') + "}",
         400, "body", "nested deeper"},
        {R"({"controller":"stsmc","colour":"red"})", 400, "colour", "unknown field"},
        {R"({"algo":"pso"})", 400, "controller", "controller: is required"},
        {R"({"controller":"lqr"})", 400, "controller", "controller:"},
        {R"({"controller":7})", 400, "controller", "must be a string"},
        {R"({"controller":"stsmc","seed":"1"})", 400, "seed", "must be an integer"},
        {R"({"controller":"stsmc","seed":1.5})", 400, "seed", "must be an integer"},
        {R"({"controller":"stsmc","seed":-3})", 400, "seed", "seed: must be >= 0, got -3"},
        {R"({"controller":"stsmc","seed":18446744073709551615})", 400, "seed", "out of range"},
        {R"({"controller":"stsmc","max_evals":0})", 400, "max_evals",
         "max_evals: must be at least 1, got 0"},
        {R"({"controller":"stsmc","time_limit":-1})", 400, "time_limit",
         "time_limit: must be a finite number > 0"},
        {R"({"controller":"stsmc","target":"low"})", 400, "target", "must be a number"},
        {R"({"controller":"stsmc","algo":"annealing"})", 400, "algo", "algo: unknown algorithm"},
        // One bounds form in JSON, the object; a fault names its entry.
        {R"({"controller":"stsmc","bounds":{"q":[1,2]}})", 400, "bounds.q",
         "bounds.q: 'q' is not a gain"},
        {R"({"controller":"stsmc","bounds":{"c":[5,1]}})", 400, "bounds.c",
         "bounds.c: c: need finite lower < upper"},
        {R"({"controller":"stsmc","bounds":"c=1:10"})", 400, "bounds", "bounds: must be an object"},
        {R"({"controller":"stsmc","scenario":"/etc/passwd"})", 400, "scenario",
         "not a shipped scenario"},
        {R"({"controller":"stsmc","scenario":"../data/scenarios/paper-nominal"})", 400, "scenario",
         "not a shipped scenario"},
        {R"({"controller":"stsmc","scenario":42})", 400, "scenario", "inline scenario object"},
        {R"({"controller":"stsmc","scenario":{"name":"x","reference":{"kind":"step","value":1},"horizon":1,"dt":0}})",
         400, "scenario", "scenario: dt"},
        // The sample limit applies to inline scenarios as to files.
        {R"({"controller":"stsmc","scenario":{"name":"x","reference":{"kind":"step","value":1},"horizon":1000,"dt":1e-5}})",
         400, "scenario", "scenario: "},
        {R"({"controller":"stsmc","scenario":{"name":"x","reference":{"kind":"step","value":1},"horizon":1,"dt":0.001,"extra":1}})",
         400, "scenario", "extra"},
    };
    for (const auto& b : bad) {
        const auto r = c.post("/v1/jobs", b.body);
        EXPECT_EQ(r.status, b.status) << b.body << " → " << r.body;
        const json j = r.json();
        ASSERT_TRUE(j.is_object()) << r.body;
        if (b.field.empty())
            EXPECT_TRUE(j["field"].is_null()) << r.body;
        else
            EXPECT_EQ(j.value("field", ""), b.field) << r.body;
        EXPECT_NE(j.value("error", "").find(b.message_part), std::string::npos)
            << b.body << " → " << r.body;
    }
    // The same words as the CLI: tuner --max-evals 0 says "--max-evals: must be at least 1, got 0".
    int rc = 0;
    const std::string cli = run_tuner({"--controller", "stsmc", "--max-evals", "0"}, &rc);
    EXPECT_EQ(rc, 2);
    EXPECT_NE(cli.find("--max-evals: must be at least 1, got 0"), std::string::npos) << cli;
    const std::string via = run_tuner(
        {"submit", "--server", server.url(), "--controller", "stsmc", "--max-evals", "0"}, &rc);
    EXPECT_EQ(rc, 2);
    EXPECT_NE(via.find("tuner: error: --max-evals: must be at least 1, got 0"), std::string::npos)
        << via;
    // A box entry's fault comes back as the flag's, in tuner's words.
    const std::string box = run_tuner(
        {"submit", "--server", server.url(), "--controller", "stsmc", "--bounds", "q=1:2"}, &rc);
    EXPECT_EQ(rc, 2);
    EXPECT_NE(run_tuner({"--controller", "stsmc", "--bounds", "q=1:2"}, &rc)
                  .find("tuner: error: --bounds: 'q' is not a gain of stsmc"),
              std::string::npos);
    EXPECT_NE(box.find("tuner: error: --bounds: 'q' is not a gain of stsmc"), std::string::npos)
        << box;

    // A body over 1 MiB: 413.
    const std::string huge =
        "{\"controller\":\"stsmc\",\"pad\":\"" + std::string(1100000, 'x') + "\"}";
    const auto big = c.post("/v1/jobs", huge);
    EXPECT_EQ(big.status, 413) << big.body.substr(0, 200);
    // Unknown job, bad query, unknown route.
    EXPECT_EQ(c.get("/v1/jobs/999").status, 404);
    EXPECT_EQ(c.get("/v1/jobs/99999999999999999999999").status, 404);
    EXPECT_EQ(c.get("/v1/jobs?status=sleeping").json().value("field", ""), "status");
    EXPECT_EQ(c.get("/v1/jobs?limit=0").status, 400);
    EXPECT_EQ(c.get("/v1/nothing").status, 404);
    EXPECT_EQ(c.post("/v1/jobs/999/cancel", std::string()).status, 404);
    // Unharmed: it still answers and runs a job.
    Client fresh(server.port());
    EXPECT_EQ(fresh.get("/v1/health").status, 200);
    const auto id = submit(fresh, {{"controller", "smc"}, {"max_evals", 60}});
    EXPECT_EQ(fresh.wait_job(id).value("status", ""), "done");
    EXPECT_EQ(fresh.get("/v1/jobs").json()["jobs"].size(), 1u);
    EXPECT_EQ(server.stop(), 0);
}

// A pagmo method on a server whose pagmo plug-in is missing: the request is valid, the server
// cannot run it. 501 naming the field and the plug-in's path, nothing queued, and the server
// goes on serving (a PSO job after it runs).
TEST(Serve, APagmoJobWithoutThePlugInIs501NamingAlgoAndTheServerGoesOn) {
    TempDir tmp;
    const e2e::ScopedEnv missing("TUNER_PAGMO_PLUGIN", "/nonexistent/tuner_pagmo.so");
    Server server(tmp.dir, {"--db", tmp.path("jobs.db")});
    Client c(server.port());
    const auto r = c.post(
        "/v1/jobs", std::string(R"({"controller":"smc","algo":"pagmo:cmaes","max_evals":60})"));
    EXPECT_EQ(r.status, 501) << r.body;
    const json e = r.json();
    EXPECT_EQ(e["field"], "algo") << r.body;
    EXPECT_NE(e["error"].get<std::string>().find("/nonexistent/tuner_pagmo.so"), std::string::npos)
        << r.body;
    EXPECT_EQ(c.get("/v1/jobs").json()["jobs"].size(), 0u);
    const auto ok =
        c.post("/v1/jobs", std::string(R"({"controller":"smc","algo":"pso","max_evals":60})"));
    ASSERT_EQ(ok.status, 201) << ok.body;
    EXPECT_EQ(c.wait_job(ok.json()["id"].get<std::int64_t>()).value("status", ""), "done");
}

// A server whose plug-in is of another build refuses pagmo jobs (501, naming why); once the file
// is replaced by this build's plug-in, the next pagmo job runs, without a restart (the refused
// file was closed again: the dynamic loader would otherwise hand back the refused object).
TEST(Serve, APlugInPutRightWhileTheServerRunsIsLoadedByTheNextJob) {
    TempDir tmp;
    const std::string plugin = tmp.path("tuner_pagmo.so");
    std::filesystem::copy_file(TUNER_FAKE_PLUGIN, plugin);
    const e2e::ScopedEnv foreign("TUNER_PAGMO_PLUGIN", plugin);
    Server server(tmp.dir, {"--db", tmp.path("jobs.db")});
    Client c(server.port());
    const std::string job = R"({"controller":"smc","algo":"pagmo:cmaes","max_evals":60})";
    const auto refused = c.post("/v1/jobs", job);
    ASSERT_EQ(refused.status, 501) << refused.body;
    EXPECT_NE(refused.json()["error"].get<std::string>().find("made by another build"),
              std::string::npos)
        << refused.body;
    // Replaced as an install does: a new file renamed over the old one.
    std::filesystem::copy_file(TUNER_REAL_PLUGIN, tmp.path("tuner_pagmo.so.new"));
    std::filesystem::rename(tmp.path("tuner_pagmo.so.new"), plugin);
    const auto ok = c.post("/v1/jobs", job);
    ASSERT_EQ(ok.status, 201) << ok.body;
    const json done = c.wait_job(ok.json()["id"].get<std::int64_t>());
    EXPECT_EQ(done.value("status", ""), "done") << done.dump();
}

TEST(Serve, BearerTokenIsRequiredWithTokenFile) {
    TempDir tmp;
    { std::ofstream(tmp.path("token")) << "s3cret-token\n"; }
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--token-file", tmp.path("token")});
    Client none(server.port()), wrong(server.port(), "s3cret-tokeN"),
        right(server.port(), "s3cret-token");
    for (const char* path : {"/v1/health", "/v1/jobs", "/v1/jobs/1", "/v1/algos"}) {
        EXPECT_EQ(none.get(path).status, 401) << path;
        EXPECT_EQ(wrong.get(path).status, 401) << path;
    }
    EXPECT_EQ(none.post("/v1/jobs", json{{"controller", "stsmc"}}).status, 401);
    const auto r = wrong.post("/v1/jobs", json{{"controller", "stsmc"}});
    EXPECT_EQ(r.status, 401);
    EXPECT_EQ(r.json().value("field", ""), "Authorization");
    EXPECT_EQ(right.get("/v1/health").status, 200);
    const auto id = submit(right, {{"controller", "stsmc"}, {"max_evals", 60}});
    EXPECT_EQ(right.wait_job(id).value("status", ""), "done");
    EXPECT_EQ(right.get("/v1/jobs").json()["jobs"].size(), 1u);
    // The client subcommands send it from --token-file.
    int rc = 0;
    run_tuner({"status", "--server", server.url(), "1"}, &rc);
    EXPECT_EQ(rc, 2);
    const json s = json::parse(run_tuner(
        {"status", "--server", server.url(), "--token-file", tmp.path("token"), "1"}, &rc));
    EXPECT_EQ(rc, 0);
    EXPECT_EQ(s["status"], "done");
    EXPECT_EQ(server.stop(), 0);
}

TEST(Serve, CancelKeepsBestSoFarAndSseStreamsEveryIteration) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--workers", "1"});
    Client c(server.port());
    // A long job (it will be cancelled), and one queued behind it.
    const auto long_id =
        submit(c, {{"controller", "stsmc"}, {"max_evals", 30000}, {"scenario", "tracking"}});
    const auto queued_id = submit(c, {{"controller", "stsmc"}, {"max_evals", 60}});
    // Its event stream, read while it runs.
    std::string events;
    std::thread reader([&] {
        Client sse(server.port());
        sse.raw().set_read_timeout(scaled_seconds(60));
        sse.raw().Get(fmt::format("/v1/jobs/{}/events", long_id), sse.headers("text/event-stream"),
                      [&](const char* data, std::size_t n) {
                          events.append(data, n);
                          return true;
                      });
    });
    ASSERT_TRUE(wait_progress(c, long_id, 3));
    // Cancel the queued one: cancelled at once, no result.
    auto r = c.post(fmt::format("/v1/jobs/{}/cancel", queued_id), std::string());
    EXPECT_EQ(r.status, 202) << r.body;
    EXPECT_EQ(c.get(fmt::format("/v1/jobs/{}", queued_id)).json()["status"], "cancelled");
    // Cancel the running one: it stops at the next iteration, best-so-far kept.
    r = c.post(fmt::format("/v1/jobs/{}/cancel", long_id), std::string());
    EXPECT_EQ(r.status, 202) << r.body;
    const json job = c.wait_job(long_id, 30);
    reader.join();
    ASSERT_EQ(job.value("status", ""), "cancelled") << job.dump();
    ASSERT_TRUE(job["result"].is_object());
    EXPECT_EQ(job["result"]["stop_reason"], "interrupted");
    EXPECT_LT(job["result"]["evaluations"].get<int>(), 30000);
    EXPECT_EQ(job["result"]["best_gains"], job["progress"]["best_gains"]);
    EXPECT_EQ(c.post(fmt::format("/v1/jobs/{}/cancel", long_id), std::string()).status, 409);
    // One progress event per history row, then the end.
    const auto rows = c.get(fmt::format("/v1/jobs/{}/history", long_id), "application/json")
                          .json()["rows"]
                          .size();
    std::size_t progress = 0;
    for (std::size_t p = 0; (p = events.find("event: progress\n", p)) != std::string::npos; ++p)
        ++progress;
    EXPECT_EQ(progress, rows);
    EXPECT_NE(events.find("event: end\ndata: {\"status\":\"cancelled\"}"), std::string::npos)
        << events.substr(events.size() > 300 ? events.size() - 300 : 0);
    // A finished job's stream replays its history and ends.
    const auto replay = c.get(fmt::format("/v1/jobs/{}/events", long_id), "text/event-stream");
    EXPECT_NE(replay.body.find("event: end"), std::string::npos);
    EXPECT_EQ(server.stop(), 0);
}

TEST(Serve, KillNineMidJobThenRestartAndResume) {
    TempDir tmp;
    const std::string db = tmp.path("jobs.db");
    const json long_job = {
        {"controller", "stsmc"}, {"seed", 4}, {"max_evals", 1200}, {"scenario", "tracking"}};
    std::int64_t a = 0, b = 0, cc = 0;
    {
        Server server(tmp.dir, {"--db", db, "--workers", "1"}, "first");
        Client c(server.port());
        a = submit(c, long_job);
        b = submit(c, {{"controller", "smc"}, {"max_evals", 60}});
        cc = submit(c, {{"controller", "astsmc"}, {"max_evals", 60}});
        ASSERT_TRUE(wait_progress(c, a, 2));
        server.kill9();
    }
    // What the crash left: integrity ok, a running job with the iterations it had, two queued.
    EXPECT_EQ(sqlite_query(db, "PRAGMA integrity_check"), "ok\n");
    EXPECT_EQ(sqlite_query(db, "SELECT id, status FROM jobs ORDER BY id"),
              fmt::format("{}|running\n{}|queued\n{}|queued\n", a, b, cc));
    const std::string rows_at_crash =
        sqlite_query(db, fmt::format("SELECT COUNT(*) FROM history WHERE job_id = {}", a));
    EXPECT_EQ(sqlite_query(db, fmt::format("SELECT iteration FROM jobs WHERE id = {}", a)),
              rows_at_crash);

    std::uint64_t evaluations_kept = 0;
    {
        // Restart without --resume: the running job is interrupted with what it had; the queued
        // run.
        Server server(tmp.dir, {"--db", db, "--workers", "1"}, "second");
        Client c(server.port());
        const json ja = c.get(fmt::format("/v1/jobs/{}", a)).json();
        EXPECT_EQ(ja["status"], "interrupted");
        EXPECT_GE(ja["progress"]["iteration"].get<int>(), 2);
        evaluations_kept = ja["progress"]["evaluations"].get<std::uint64_t>();
        EXPECT_GT(evaluations_kept, 0u);
        EXPECT_FALSE(ja["error"].is_null());
        EXPECT_EQ(c.wait_job(b).value("status", ""), "done");
        EXPECT_EQ(c.wait_job(cc).value("status", ""), "done");
        EXPECT_EQ(c.get(fmt::format("/v1/jobs/{}", a)).json()["status"], "interrupted");
        EXPECT_EQ(server.stop(), 0);
    }
    {
        // --resume: runs it again with the same seed, and gets tuner --json's result.
        Server server(tmp.dir, {"--db", db, "--workers", "1", "--resume"}, "third");
        Client c(server.port());
        const json ja = c.wait_job(a, 60);
        ASSERT_EQ(ja.value("status", ""), "done") << ja.dump();
        EXPECT_EQ(ja["attempts"], 2);
        int rc = 0;
        const json cli =
            json::parse(run_tuner({"--controller", "stsmc", "--seed", "4", "--max-evals", "1200",
                                   "--scenario", source("data/scenarios/tracking.json"), "--json"},
                                  &rc));
        EXPECT_EQ(comparable(ja["result"]), comparable(cli));
        EXPECT_EQ(c.get("/v1/jobs").json()["jobs"].size(), 3u);
        EXPECT_EQ(server.stop(), 0);
    }
    EXPECT_EQ(sqlite_query(db, "PRAGMA integrity_check"), "ok\n");
    std::printf(
        "[ crash test ] kill -9 with job %lld running at %llu evaluations: integrity ok, job "
        "interrupted "
        "with its progress, queued jobs ran after restart, --resume gave tuner --json's result\n",
        static_cast<long long>(a), static_cast<unsigned long long>(evaluations_kept));
}
