// `tuner serve` against what one client can do to it (the reliability issue, items 5, 6, 8, 9,
// 10, 11 and 14): raw sockets on loopback, bounded in count and time; every server is killed at
// the end by the harness.
#include <arpa/inet.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <string>
#include <thread>
#include <vector>

#include "serve/serve_harness.hpp"

using namespace serve_test;
using Json = nlohmann::json;

namespace {

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

// A TCP connection from `source` (any address of 127.0.0.0/8) to the server.
int connect_from(const std::string& source, int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return -1;
    sockaddr_in src{};
    src.sin_family = AF_INET;
    ::inet_pton(AF_INET, source.c_str(), &src.sin_addr);
    if (::bind(fd, reinterpret_cast<sockaddr*>(&src), sizeof src) != 0) {
        ::close(fd);
        return -1;
    }
    sockaddr_in dst{};
    dst.sin_family = AF_INET;
    dst.sin_port = htons(static_cast<std::uint16_t>(port));
    ::inet_pton(AF_INET, "127.0.0.1", &dst.sin_addr);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&dst), sizeof dst) != 0) {
        ::close(fd);
        return -1;
    }
    timeval tv{static_cast<time_t>(e2e::scaled_timeout(10)), 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    return fd;
}

void send_all(int fd, const std::string& s) {
    std::size_t off = 0;
    while (off < s.size()) {
        const ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
        if (n <= 0) return;
        off += static_cast<std::size_t>(n);
    }
}

// Everything the server sends until it closes (or the receive timeout).
std::string read_all(int fd) {
    std::string out;
    char buf[4096];
    for (;;) {
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n <= 0) break;
        out.append(buf, static_cast<std::size_t>(n));
    }
    return out;
}

// One raw request on a fresh connection; the whole answer (the server closes after it, or the
// request says Connection: close).
std::string raw_request(int port, const std::string& request) {
    const int fd = connect_from("127.0.0.1", port);
    if (fd < 0) return "";
    send_all(fd, request);
    std::string answer = read_all(fd);
    ::close(fd);
    return answer;
}

int status_of(const std::string& answer) {
    return answer.size() > 12 && answer.rfind("HTTP/1.1 ", 0) == 0 ? std::stoi(answer.substr(9, 3))
                                                                   : 0;
}

std::string post_request(int port, const std::string& path, const std::string& extra_headers,
                         const std::string& body) {
    return "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
           "\r\nConnection: close\r\n" + extra_headers +
           "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

const std::string kJob = R"({"controller":"stsmc","max_evals":30})";

}  // namespace

// Item 6: 100 connections that send a header line every 0.3 s hold no thread; /v1/health
// answers within a second meanwhile, and each slow head is closed at --header-timeout.
TEST(ServeHardening, SlowHeadsDoNotStallTheApi) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--header-timeout", "1.5"});
    std::vector<int> slow;
    for (int i = 0; i < 100; ++i) {
        // 20 connections from each of five loopback addresses (under the per-client cap)
        const int fd = connect_from("127.0.0." + std::to_string(10 + i / 20), server.port());
        ASSERT_GE(fd, 0);
        send_all(fd, "GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n");
        slow.push_back(fd);
    }
    const double start = now_s();
    double worst = 0;
    int answered = 0;
    Client c(server.port());
    while (now_s() - start < 1.2) {
        for (int fd : slow) send_all(fd, "X-Slow: 1\r\n");
        const double t0 = now_s();
        const auto r = c.get("/v1/health");
        worst = std::max(worst, now_s() - t0);
        answered += r.status == 200;
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
    EXPECT_GE(answered, 3);
    EXPECT_LT(worst, e2e::scaled_timeout(1.0)) << "/v1/health took " << worst << " s";
    // The slow heads are cut at the header timeout: each gets a 408 and the connection closes.
    int timed_out = 0;
    for (int fd : slow) {
        const std::string answer = read_all(fd);
        timed_out += status_of(answer) == 408;
        ::close(fd);
    }
    EXPECT_EQ(timed_out, 100);
    EXPECT_LT(now_s() - start, e2e::scaled_timeout(6.0));
}

TEST(ServeHardening, OneClientAddressGetsAtMostItsShareOfConnections) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--max-client-connections", "8"});
    std::vector<int> held;
    for (int i = 0; i < 8; ++i) held.push_back(connect_from("127.0.0.20", server.port()));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const int extra = connect_from("127.0.0.20", server.port());
    ASSERT_GE(extra, 0);
    const std::string refused = read_all(extra);
    EXPECT_EQ(status_of(refused), 503) << refused;
    ::close(extra);
    // Another address is served meanwhile.
    const int other = connect_from("127.0.0.21", server.port());
    send_all(other, "GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(server.port()) +
                        "\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(status_of(read_all(other)), 200);
    ::close(other);
    for (int fd : held) ::close(fd);
}

// Item 5: the 1 MiB limit holds for a chunked body (decoded size), and encodings are refused.
TEST(ServeHardening, BodyLimitHoldsForChunkedAndEncodedBodies) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db")});
    const int fd = connect_from("127.0.0.1", server.port());
    ASSERT_GE(fd, 0);
    send_all(fd, "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(server.port()) +
                     "\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n");
    const std::string chunk(64 * 1024, ' ');
    char size[32];
    std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
    for (int i = 0; i < 24; ++i) send_all(fd, size + chunk + "\r\n");  // 1.5 MiB
    send_all(fd, "0\r\n\r\n");
    const std::string answer = read_all(fd);
    ::close(fd);
    EXPECT_EQ(status_of(answer), 413) << answer.substr(0, 300);

    const std::string gz = raw_request(
        server.port(), post_request(server.port(), "/v1/jobs",
                                    "Content-Type: application/json\r\nContent-Encoding: gzip\r\n",
                                    std::string("\x1f\x8b\x08\x00", 4)));
    EXPECT_EQ(status_of(gz), 415) << gz;
    EXPECT_NE(gz.find("Content-Encoding"), std::string::npos) << gz;
    // A small chunked body is fine.
    const std::string ok = raw_request(
        server.port(),
        "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(server.port()) +
            "\r\nConnection: close\r\nContent-Type: application/json\r\nTransfer-Encoding: "
            "chunked\r\n\r\n" +
            fmt::format("{:x}\r\n{}\r\n0\r\n\r\n", kJob.size(), kJob));
    EXPECT_EQ(status_of(ok), 201) << ok;
}

// Item 8: no cross-site request creates or cancels a job.
TEST(ServeHardening, CrossSiteRequestsAreRefused) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--allow-origin", "http://lab.example:9"});
    const int port = server.port();
    const std::string plain =
        raw_request(port, post_request(port, "/v1/jobs", "Content-Type: text/plain\r\n", kJob));
    EXPECT_EQ(status_of(plain), 415) << plain;
    const std::string form = raw_request(
        port, post_request(port, "/v1/jobs", "Content-Type: application/x-www-form-urlencoded\r\n",
                           kJob));
    EXPECT_EQ(status_of(form), 415) << form;
    const std::string evil = raw_request(
        port,
        post_request(port, "/v1/jobs",
                     "Content-Type: application/json\r\nOrigin: http://evil.example\r\n", kJob));
    EXPECT_EQ(status_of(evil), 403) << evil;
    EXPECT_NE(evil.find("Origin"), std::string::npos);
    const std::string cancel = raw_request(
        port, post_request(port, "/v1/jobs/1/cancel",
                           "Content-Type: text/plain\r\nOrigin: http://evil.example\r\n", ""));
    EXPECT_EQ(status_of(cancel), 403) << cancel;
    // DNS rebinding: a foreign name in Host.
    const std::string rebound =
        raw_request(port, "GET /v1/jobs HTTP/1.1\r\nHost: evil.example:" + std::to_string(port) +
                              "\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(status_of(rebound), 403) << rebound;
    // The server's own origin, and the one --allow-origin names, are fine.
    const std::string own = raw_request(
        port, post_request(port, "/v1/jobs",
                           "Content-Type: application/json\r\nOrigin: http://127.0.0.1:" +
                               std::to_string(port) + "\r\n",
                           kJob));
    EXPECT_EQ(status_of(own), 201) << own;
    const std::string lab = raw_request(
        port,
        post_request(port, "/v1/jobs",
                     "Content-Type: application/json\r\nOrigin: http://lab.example:9\r\n", kJob));
    EXPECT_EQ(status_of(lab), 201) << lab;
    Client c(port);
    EXPECT_EQ(c.get("/v1/jobs").json()["jobs"].size(), 2u);  // only the two allowed ones
}

// Item 14: the whole Authorization value is compared.
TEST(ServeHardening, TheBearerTokenIsComparedWhole) {
    TempDir tmp;
    e2e::write_file(tmp.path("token"), "s3cret-token\n");
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--token-file", tmp.path("token")});
    const int port = server.port();
    auto get_with = [&](const std::string& auth) {
        return status_of(
            raw_request(port, "GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                                  "\r\nAuthorization: " + auth + "\r\nConnection: close\r\n\r\n"));
    };
    EXPECT_EQ(get_with("Bearer s3cret-token"), 200);
    EXPECT_EQ(get_with(std::string("Bearer s3cret-token\0junk", 24)), 401);
    EXPECT_EQ(get_with("Bearer s3cret-tokenjunk"), 401);
    EXPECT_EQ(get_with("Bearer s3cret-toke"), 401);
    EXPECT_EQ(get_with("Bearer S3cret-token"), 401);
}

// Item 9: an inline scenario gives the CLI's result bit for bit; its cost terms are summed in
// the file's order (here not alphabetical), and a duplicate key is refused as in a file.
TEST(ServeHardening, AnInlineScenarioEqualsTheSameFileInTheCli) {
    TempDir tmp;
    const std::string scenario = R"({
  "name": "order",
  "reference": {"kind": "step", "value": 0.7853981633974483},
  "horizon": 2, "dt": 0.001,
  "cost": {"itse": 0.5, "itae": 1.0, "control_energy": 0.0001}
})";
    e2e::write_file(tmp.path("order.json"), scenario);
    int rc = 0;
    const std::string cli =
        run_tuner({"--controller", "stsmc", "--scenario", tmp.path("order.json"), "--seed", "3",
                   "--max-evals", "300", "--json"},
                  &rc);
    ASSERT_EQ(rc, 0) << cli;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db")});
    const std::string url = server.url();
    const std::string via =
        run_tuner({"submit", "--server", url, "--controller", "stsmc", "--scenario",
                   tmp.path("order.json"), "--seed", "3", "--max-evals", "300", "--wait"},
                  &rc);
    ASSERT_EQ(rc, 0) << via;
    const Json a = Json::parse(cli), b = Json::parse(via);
    // Bit for bit: the costs' exact decimal forms (17 significant digits) are equal.
    EXPECT_EQ(a["best_cost"].dump(), b["best_cost"].dump());
    EXPECT_EQ(comparable(a)["best_gains"].dump(), comparable(b)["best_gains"].dump());

    Client c(server.port());
    const auto dup = c.post("/v1/jobs", std::string(R"({"controller":"stsmc","seed":1,"seed":2})"));
    EXPECT_EQ(dup.status, 400) << dup.body;
    EXPECT_NE(dup.body.find("duplicate"), std::string::npos) << dup.body;
}

// Item 10: a request over --max-job-work is refused, naming the field.
TEST(ServeHardening, AJobOverTheWorkCapIsRefusedWithANamed400) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--max-job-work", "1e6"});
    Client c(server.port());
    const auto r = c.post("/v1/jobs", std::string(R"({"controller":"stsmc","max_evals":3000})"));
    EXPECT_EQ(r.status, 400) << r.body;
    EXPECT_EQ(r.json()["field"], "max_evals") << r.body;
    EXPECT_NE(r.body.find("--max-job-work"), std::string::npos) << r.body;
    // 1 variant x 5000 samples x 100 evaluations = 5e5 plant steps: under the cap.
    EXPECT_EQ(c.post("/v1/jobs", std::string(R"({"controller":"stsmc","max_evals":100})")).status,
              201);
}

// Item 10: a cancel stops a job inside a long batch (96 plant variants x 200 000 samples: one
// PSO iteration is minutes of work), and a second signal ends the server at once.
TEST(ServeHardening, CancelStopsALongBatchAndASecondSignalEndsAtOnce) {
    TempDir tmp;
    std::string variants;
    for (int i = 0; i < 96; ++i)
        variants += fmt::format("{}{{\"J\": {}}}", i ? "," : "", 1.0 + 0.001 * i);
    const std::string heavy =
        R"({"controller":"stsmc","max_evals":3000,"scenario":{"name":"heavy","reference":{"kind":"step","value":0.5},"horizon":200,"dt":0.001,"plant_variants":[)" +
        variants + "]}}";
    Server server(tmp.dir, {"--db", tmp.path("jobs.db"), "--max-job-work", "1e12"});
    Client c(server.port());
    const auto created = c.post("/v1/jobs", heavy);
    ASSERT_EQ(created.status, 201) << created.body;
    const auto id = created.json()["id"].get<std::int64_t>();
    for (int i = 0;
         i < 500 && c.get("/v1/jobs/" + std::to_string(id)).json()["status"] != "running"; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const double t0 = now_s();
    ASSERT_EQ(c.post("/v1/jobs/" + std::to_string(id) + "/cancel", std::string()).status, 202);
    const Json end = c.wait_job(id, 20);
    EXPECT_EQ(end["status"], "cancelled") << end.dump();
    EXPECT_LT(now_s() - t0, e2e::scaled_timeout(3.0));

    // Another long job, then two signals: the process ends at once (128 + the second signal),
    // without the clean stop's last line. Two different signals, sent while the server is
    // stopped, are both pending when it resumes (two SIGTERMs could merge into one).
    ASSERT_EQ(c.post("/v1/jobs", heavy).status, 201);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ::kill(server.pid(), SIGSTOP);
    ::kill(server.pid(), SIGTERM);
    ::kill(server.pid(), SIGINT);
    ::kill(server.pid(), SIGCONT);
    const int code = server.stop(10);
    EXPECT_TRUE(code == 128 + SIGTERM || code == 128 + SIGINT) << code;
    EXPECT_EQ(server.stdout_text().find("tuner serve: stopped"), std::string::npos);
}

// Item 11: a second server on the same job store refuses to start, with one line.
TEST(ServeHardening, ASecondServerOnTheSameStoreRefusesToStart) {
    TempDir tmp;
    Server first(tmp.dir, {"--db", tmp.path("jobs.db")}, "first");
    int rc = 0;
    const std::string out = run_tuner({"serve", "--port", "0", "--db", tmp.path("jobs.db")}, &rc);
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find("another tuner serve is using this job store"), std::string::npos) << out;
    EXPECT_NE(out.find("--db"), std::string::npos) << out;
    EXPECT_EQ(out.find("listening"), std::string::npos) << out;
    EXPECT_TRUE(first.running());
}

// `tuner fetch --history` prints the result first, then writes the file: a full disk there
// (/dev/full fails every write with ENOSPC) names the flag and the file and exits 1.
TEST(ServeHardening, FetchPrintsTheResultBeforeALateHistoryWriteFails) {
    TempDir tmp;
    Server server(tmp.dir, {"--db", tmp.path("jobs.db")});
    Client c(server.port());
    const auto created = c.post("/v1/jobs", kJob);
    ASSERT_EQ(created.status, 201) << created.body;
    const auto id = created.json()["id"].get<std::int64_t>();
    ASSERT_EQ(c.wait_job(id)["status"], "done");
    int rc = 0;
    const std::string out = run_tuner(
        {"fetch", std::to_string(id), "--server", server.url(), "--history", "/dev/full"}, &rc);
    EXPECT_EQ(rc, 1) << out;
    // stdout (the result, whole) then stderr's one line
    const auto end = out.find("\n}\n");
    ASSERT_NE(end, std::string::npos) << out;
    const Json result = Json::parse(out.substr(0, end + 3), nullptr, false);
    ASSERT_TRUE(result.is_object()) << out;
    EXPECT_EQ(result["evaluations"], 30);
    const std::string err = out.substr(end + 3);
    EXPECT_NE(err.find("--history: /dev/full"), std::string::npos) << err;
    EXPECT_NE(err.find("No space left"), std::string::npos) << err;
}
