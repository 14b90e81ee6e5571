// One version: every program's --version and the service's /v1/health report the version that
// the top-level CMakeLists.txt declares in project(... VERSION x.y.z), read here from that file's
// text (not from the generated header the programs use).
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>

#include "e2e_support.hpp"
#include "serve/serve_harness.hpp"

namespace {

// "x.y.z" from "project(pendulum_tuner VERSION x.y.z ...)".
std::string declared_version() {
    const std::string text = e2e::read_file(e2e::source_path("CMakeLists.txt"));
    const std::string key = "project(pendulum_tuner VERSION ";
    const auto at = text.find(key);
    if (at == std::string::npos) return "";
    std::string v;
    for (std::size_t i = at + key.size();
         i < text.size() && (std::isdigit(static_cast<unsigned char>(text[i])) || text[i] == '.');
         ++i)
        v += text[i];
    return v;
}

}  // namespace

TEST(Version, EveryProgramPrintsTheDeclaredVersion) {
    const std::string version = declared_version();
    ASSERT_EQ(std::count(version.begin(), version.end(), '.'), 2) << "'" << version << "'";
    for (const char* program : {"simulate", "tuner", "compare"}) {
        // --version needs none of the required flags, and wins over a bad one after it.
        for (const auto& args : {std::vector<std::string>{"--version"},
                                 std::vector<std::string>{"--version", "--controller", "nope"}}) {
            const e2e::Run r = e2e::run(program, args);
            EXPECT_EQ(r.exit_code, 0) << program << ": " << r.err;
            EXPECT_EQ(r.out, std::string(program) + " (pendulum-tuner) " + version + "\n");
            EXPECT_EQ(r.err, "") << program;
        }
        const e2e::Run help = e2e::run(program, {"--help"});
        EXPECT_NE(help.out.find("--version"), std::string::npos) << program;
    }
}

TEST(Version, ServiceHealthReportsTheDeclaredVersion) {
    serve_test::TempDir tmp;
    serve_test::Server server(tmp.dir, {"--db", tmp.path("jobs.db")});
    serve_test::Client c(server.port());
    const auto r = c.get("/v1/health");
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(r.json().value("version", std::string()), declared_version());
}
