// `tuner` without the service's libraries (apps/CMakeLists.txt, apps/tuner.cpp): a tuning run
// loads none of them, a service subcommand is handed over to `tuner-service` beside `tuner`
// (same process, same arguments), and without `tuner-service` it fails with one line naming it.
// The dynamic loader's own trace (LD_DEBUG=files, glibc) is the independent witness of what was
// loaded; the trace goes on across the exec, which the loader of the new program writes.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <string>

#include "e2e_support.hpp"

namespace {

// A client command that reaches the service's code and fails there, quickly: nothing listens on
// port 1 of the loopback.
const std::vector<std::string> kStatus = {"status", "--server", "http://127.0.0.1:1"};

}  // namespace

#ifdef TUNER_SERVICE_IN_TUNER
#define SKIP_IN_THE_MPI_BUILD() GTEST_SKIP() << "the MPI build keeps the service inside tuner"
#else
#define SKIP_IN_THE_MPI_BUILD() (void)0
#endif

TEST(ServiceProgram, ATuningRunLoadsNoServiceLibraryAServiceCommandRunsTunerService) {
    SKIP_IN_THE_MPI_BUILD();
    const e2e::ScopedEnv trace("LD_DEBUG", "files");
    const auto tune =
        e2e::run("tuner", {"--algo", "pso", "--controller", "smc", "--max-evals", "60"});
    ASSERT_EQ(tune.exit_code, 0) << describe(tune);
    for (const char* lib : {"libcpp-httplib", "libsqlite3", "libssl"})
        EXPECT_EQ(tune.err.find(lib), std::string::npos) << lib << "\n" << tune.err;

    // The same witness shows the hand-over: the loader starts a second program in the same
    // process (it keeps argv[0], so it names it "tuner" too), and that one loads cpp-httplib.
    const auto count = [](const std::string& text, const std::string& what) {
        std::size_t n = 0;
        for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
        return n;
    };
    EXPECT_EQ(count(tune.err, "transferring control"), 1u) << tune.err;
    const auto status = e2e::run("tuner", kStatus);
    EXPECT_NE(status.exit_code, 0) << describe(status);
    EXPECT_EQ(count(status.err, "transferring control"), 2u) << status.err;
    EXPECT_NE(status.err.find("libcpp-httplib"), std::string::npos) << status.err;
}

TEST(ServiceProgram, TheHandOverKeepsTheArgumentsAndTheExitCodes) {
    // The service's answer to the same client command, from tuner and from tuner-service itself:
    // the same exit code and the same error line (the service names the server it could not reach).
    const auto via_tuner = e2e::run("tuner", kStatus);
    const auto direct = e2e::run("tuner-service", kStatus);
    EXPECT_NE(via_tuner.exit_code, 0) << describe(via_tuner);
    EXPECT_EQ(via_tuner.exit_code, direct.exit_code) << describe(via_tuner) << describe(direct);
    EXPECT_EQ(via_tuner.err, direct.err);
    EXPECT_NE(via_tuner.err.find("127.0.0.1:1"), std::string::npos) << via_tuner.err;
    // A bad flag of a service subcommand is refused by tuner itself (exit 2), as before.
    const auto bad = e2e::run("tuner", {"serve", "--port", "x"});
    EXPECT_EQ(bad.exit_code, 2) << describe(bad);
    EXPECT_EQ(e2e::count_lines(bad.err), 1u) << bad.err;
}

TEST(ServiceProgram, WithoutTunerServiceAServiceCommandFailsWithOneLine) {
    SKIP_IN_THE_MPI_BUILD();
    const std::string dir = e2e::temp_dir() + "/alone";
    std::filesystem::create_directories(dir);
    const std::string copy = dir + "/tuner";
    std::filesystem::copy_file(e2e::bin("tuner"), copy);
    const auto r = e2e::run(copy, kStatus);
    EXPECT_EQ(r.exit_code, 1) << describe(r);
    EXPECT_EQ(e2e::count_lines(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find("status: cannot run " + dir + "/tuner-service"), std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("No such file or directory"), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
}
