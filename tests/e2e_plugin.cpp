// The pagmo plug-in (optimizers/pagmo_plugin.hpp, README "Installing"): a program that uses no
// pagmo method never loads libpagmo; a missing, broken or foreign plug-in refuses the pagmo
// methods with one line naming the file and the loader's reason (exit 1) and leaves every other
// algorithm working. The dynamic loader's own trace (LD_DEBUG=files, glibc) is the independent
// witness of what was loaded.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <string>

#include "e2e_support.hpp"

namespace {

const std::vector<std::string> kPagmoRun = {"--algo", "pagmo:cmaes", "--controller",
                                            "smc",    "--max-evals", "60"};
const std::vector<std::string> kPsoRun = {"--algo", "pso",         "--controller",
                                          "smc",    "--max-evals", "60"};

}  // namespace

TEST(PagmoPlugin, NotLoadedByAPsoRunLoadedByAPagmoRun) {
    {
        const e2e::ScopedEnv trace("LD_DEBUG", "files");
        const auto pso = e2e::run("tuner", kPsoRun);
        ASSERT_EQ(pso.exit_code, 0) << describe(pso);
        // The loader traces each object it opens: none of pagmo's.
        EXPECT_EQ(pso.err.find("libpagmo"), std::string::npos) << pso.err;
        EXPECT_EQ(pso.err.find("tuner_pagmo"), std::string::npos) << pso.err;
        EXPECT_EQ(pso.err.find("libboost_serialization"), std::string::npos) << pso.err;
        // The witness works: the same trace shows what a pagmo run opens.
        const auto pagmo = e2e::run("tuner", kPagmoRun);
        ASSERT_EQ(pagmo.exit_code, 0) << describe(pagmo);
        EXPECT_NE(pagmo.err.find("tuner_pagmo.so"), std::string::npos) << pagmo.err;
        EXPECT_NE(pagmo.err.find("libpagmo"), std::string::npos) << pagmo.err;
    }
    // --list-algos names the pagmo methods without loading the plug-in.
    const e2e::ScopedEnv missing("TUNER_PAGMO_PLUGIN", "/nonexistent/tuner_pagmo.so");
    const auto list = e2e::run("tuner", {"--list-algos"});
    ASSERT_EQ(list.exit_code, 0) << describe(list);
    EXPECT_NE(list.out.find("pagmo:cmaes"), std::string::npos) << list.out;
    EXPECT_NE(list.out.find("pagmo:compass_search"), std::string::npos) << list.out;
}

TEST(PagmoPlugin, MissingPluginRefusesPagmoOnlyWithOneLine) {
    const std::string path = e2e::temp_dir() + "/none/tuner_pagmo.so";
    const e2e::ScopedEnv missing("TUNER_PAGMO_PLUGIN", path);
    const auto r = e2e::run("tuner", kPagmoRun);
    EXPECT_EQ(r.exit_code, 1) << describe(r);
    EXPECT_EQ(e2e::count_lines(r.err), 1u) << r.err;
    EXPECT_EQ(r.err.rfind("tuner: failure: pagmo:cmaes needs the pagmo plug-in " + path, 0), 0u)
        << r.err;
    EXPECT_NE(r.err.find("cannot open shared object file"), std::string::npos) << r.err;  // dlerror
    EXPECT_TRUE(r.out.empty()) << r.out;

    const auto pso = e2e::run("tuner", kPsoRun);
    EXPECT_EQ(pso.exit_code, 0) << describe(pso);
    const auto nlopt = e2e::run(
        "tuner", {"--algo", "nlopt:LN_BOBYQA", "--controller", "smc", "--max-evals", "60"});
    EXPECT_EQ(nlopt.exit_code, 0) << describe(nlopt);

    // tuner pareto needs the plug-in too, and says so before any work.
    const std::string out = e2e::temp_dir();
    const auto pareto = e2e::run("tuner", {"pareto", "--controller", "smc", "--pop", "8", "--gens",
                                           "1", "--out", out + "/front"});
    EXPECT_EQ(pareto.exit_code, 1) << describe(pareto);
    EXPECT_EQ(e2e::count_lines(pareto.err), 1u) << pareto.err;
    EXPECT_NE(pareto.err.find("tuner pareto needs the pagmo plug-in " + path), std::string::npos)
        << pareto.err;
}

TEST(PagmoPlugin, BrokenOrForeignPluginIsRefused) {
    {  // not a shared object at all
        const std::string path = e2e::temp_dir() + "/tuner_pagmo.so";
        e2e::write_file(path, "not an ELF file\n");
        const e2e::ScopedEnv broken("TUNER_PAGMO_PLUGIN", path);
        const auto r = e2e::run("tuner", kPagmoRun);
        EXPECT_EQ(r.exit_code, 1) << describe(r);
        EXPECT_EQ(e2e::count_lines(r.err), 1u) << r.err;
        EXPECT_NE(r.err.find("needs the pagmo plug-in " + path + ": "), std::string::npos) << r.err;
    }
    {  // a plug-in of another build
        const e2e::ScopedEnv foreign("TUNER_PAGMO_PLUGIN", TUNER_FAKE_PLUGIN);
        const auto r = e2e::run("tuner", kPagmoRun);
        EXPECT_EQ(r.exit_code, 1) << describe(r);
        EXPECT_EQ(e2e::count_lines(r.err), 1u) << r.err;
        EXPECT_NE(r.err.find(std::string("needs the pagmo plug-in ") + TUNER_FAKE_PLUGIN),
                  std::string::npos)
            << r.err;
        EXPECT_NE(r.err.find("made by another build (another-build;"), std::string::npos) << r.err;
        const auto pso = e2e::run("tuner", kPsoRun);
        EXPECT_EQ(pso.exit_code, 0) << describe(pso);
    }
}
