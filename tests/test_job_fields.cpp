// The job fields' table (apps/common/job_fields.hpp) and validation by field: the tuning library
// names the field, the command line's edge the flag.
#include <gtest/gtest.h>

#include <set>

#include "apps/common/app_common.hpp"
#include "apps/common/job_fields.hpp"
#include "apps/tuning/tuning.hpp"
#include "core/controller.hpp"

namespace pendulum::app {
namespace {

TEST(JobFields, EveryFieldHasOneFlagAndBackAndNoNameTwice) {
    std::set<std::string_view> names, flags;
    for (const auto& f : kJobFields) {
        EXPECT_TRUE(names.insert(f.name).second) << f.name;
        EXPECT_TRUE(flags.insert(f.flag).second) << f.flag;
        ASSERT_EQ(job_field(f.name), &f);
        ASSERT_EQ(job_field_of_flag(f.flag), &f);
        EXPECT_EQ(f.flag.substr(0, 2), "--");
    }
    EXPECT_EQ(job_field("colour"), nullptr);
    EXPECT_EQ(job_field_of_flag("--max_evals"), nullptr);  // the JSON spelling is no flag
    EXPECT_EQ(job_flag("max_evals"), "--max-evals");
    EXPECT_EQ(job_flag("time_limit"), "--time-limit");
    EXPECT_THROW(job_flag("colour"), std::logic_error);
}

TEST(JobFields, TheServiceTakesEveryFieldButThreadsAndSuitesTheProblemOnes) {
    std::set<std::string_view> service, problem;
    for (const auto& f : kJobFields) {
        if (f.service) service.insert(f.name);
        if (f.suite_problem) problem.insert(f.name);
    }
    EXPECT_EQ(service.count("threads"), 0u);  // the server's own (--workers), not a job's
    EXPECT_EQ(service.size(), std::size(kJobFields) - 1);
    EXPECT_EQ(problem, (std::set<std::string_view>{"controller", "scenario", "bounds"}));
}

TEST(JobFields, AFieldErrorNamesTheFieldAndSaysTheFlagAtTheEdge) {
    const FieldError e("max_evals", "must be at least 1, got 0");
    EXPECT_STREQ(e.what(), "max_evals: must be at least 1, got 0");
    EXPECT_EQ(e.flag_message(), "--max-evals: must be at least 1, got 0");
    EXPECT_EQ(FieldError("nothing", "x").flag_message(), "nothing: x");  // not a job field
}

TuneFields valid_fields() {
    TuneFields f;
    f.controller = "stsmc";
    f.scenario_path = "paper-nominal";
    return f;
}

void expect_field(const TuneFields& f, const std::string& field, const std::string& problem) {
    try {
        (void)build_tune_request(f);
        ADD_FAILURE() << "no FieldError for " << field;
    } catch (const FieldError& e) {
        EXPECT_EQ(e.field(), field);
        EXPECT_NE(e.problem().find(problem), std::string::npos) << e.problem();
    }
}

TEST(JobFields, BuildTuneRequestRejectsEachBadFieldByItsName) {
    EXPECT_NO_THROW((void)build_tune_request(valid_fields()));
    auto f = valid_fields();
    f.controller.clear();
    expect_field(f, "controller", "is required");
    f = valid_fields();
    f.controller = "lqr";
    expect_field(f, "controller", "lqr");
    f = valid_fields();
    f.scenario_path = "no-such-scenario";
    expect_field(f, "scenario", "is not a shipped scenario");
    f = valid_fields();
    f.seed = -1;
    expect_field(f, "seed", "must be >= 0");
    f = valid_fields();
    f.threads = -2;
    expect_field(f, "threads", "must be 0 (all cores)");
    f = valid_fields();
    f.max_evals = 0;
    expect_field(f, "max_evals", "must be at least 1, got 0");
    f = valid_fields();
    f.swarm = 2'000'000;
    expect_field(f, "swarm", "must be at most 1000000");
    f = valid_fields();
    f.iterations = -3;
    expect_field(f, "iterations", "must be at least 1, got -3");
    f = valid_fields();
    f.time_limit = 0.0;
    expect_field(f, "time_limit", "finite number > 0");
    f = valid_fields();
    f.target = HUGE_VAL;
    expect_field(f, "target", "must be finite");
    f = valid_fields();
    f.algo = "pso:nonsense";
    TuneRequest req = build_tune_request(f);
    try {
        (void)probe_algorithm(req);
        ADD_FAILURE() << "pso:nonsense was accepted";
    } catch (const FieldError& e) {
        EXPECT_EQ(e.field(), "algo");
    }
}

TEST(JobFields, TheBoundsTextBecomesTheJsonFormItemByItem) {
    const auto j = bounds_text_to_json("--bounds", "c=1:10,k1=0.1:20");
    EXPECT_EQ(j.dump(), R"({"c":[1.0,10.0],"k1":[0.1,20.0]})");
    EXPECT_TRUE(bounds_text_to_json("--bounds", "").empty());
    // The text's own faults are the flag's, before any controller is known.
    EXPECT_THROW((void)bounds_text_to_json("--bounds", "c=1"), UsageError);
    EXPECT_THROW((void)bounds_text_to_json("--bounds", "c=1:2,c=3:4"), UsageError);
    // The JSON form of it moves the same gains as the text form.
    const ControllerKind stsmc = controller_kind("stsmc");
    std::vector<double> lo_text, hi_text, lo_json, hi_json;
    apply_bounds_flag("--bounds", "c=1:10,k1=0.1:20", stsmc, lo_text, hi_text);
    apply_bounds_json(j, "", "bounds", stsmc, lo_json, hi_json);
    EXPECT_EQ(lo_text, lo_json);
    EXPECT_EQ(hi_text, hi_json);
    EXPECT_EQ(lo_json[0], 1.0);
    EXPECT_EQ(hi_json[1], 20.0);
}

}  // namespace
}  // namespace pendulum::app
