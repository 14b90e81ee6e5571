// The controller catalogue against docs/model.md §3.8, value by value.
#include <gtest/gtest.h>

#include <cmath>

#include "core/controller.hpp"
#include "core/errors.hpp"

using namespace pendulum;

TEST(Controller, DefaultBoundsAreSpecValuesElementByElement) {
    // Also the canary for GCC 12's AVX-512 SLP miscompile, which turned {0.1, 0.1, 0.1, 0.0}
    // into four 0.1s (ARCHITECTURE.md): n's lower bound must be exactly 0.
    const auto& a = controller_info(controller_kind("astsmc"));
    ASSERT_EQ(a.lower.size(), 4u);
    EXPECT_EQ(a.lower[0], 0.1);
    EXPECT_EQ(a.lower[1], 0.1);
    EXPECT_EQ(a.lower[2], 0.1);
    EXPECT_EQ(a.lower[3], 0.0);
    EXPECT_EQ(a.upper[0], 20.0);
    EXPECT_EQ(a.upper[1], 50.0);
    EXPECT_EQ(a.upper[2], 50.0);
    EXPECT_EQ(a.upper[3], 0.1);
    const auto& s = controller_info(controller_kind("stsmc"));
    EXPECT_EQ(s.lower, (std::vector<double>{0.1, 0.1, 0.1}));
    EXPECT_EQ(s.upper, (std::vector<double>{20.0, 50.0, 50.0}));
    const auto& m = controller_info(controller_kind("smc"));
    EXPECT_EQ(m.lower, (std::vector<double>{0.1, 0.1}));
    EXPECT_EQ(m.upper, (std::vector<double>{20.0, 50.0}));
}

TEST(Controller, GainNamesInSpecOrder) {
    EXPECT_EQ(controller_info(controller_kind("smc")).gain_names,
              (std::vector<std::string>{"c", "k"}));
    EXPECT_EQ(controller_info(controller_kind("stsmc")).gain_names,
              (std::vector<std::string>{"c", "k1", "k2"}));
    EXPECT_EQ(controller_info(controller_kind("astsmc")).gain_names,
              (std::vector<std::string>{"c", "k3", "k4", "n"}));
}

TEST(Controller, PaperGainsAreTable3) {
    EXPECT_EQ(controller_info(controller_kind("stsmc")).paper_gains,
              (std::vector<double>{6.8089, 4.9999, 3.7992}));
    EXPECT_EQ(controller_info(controller_kind("astsmc")).paper_gains[3], 0.0009);
}

TEST(Controller, ParseRejectsUnknownNamesWithTheName) {
    EXPECT_EQ(parse_controller("astsmc"), controller_kind("astsmc"));
    try {
        parse_controller("lqr", "", "--controller");
        FAIL() << "no exception";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("lqr"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("--controller"), std::string::npos);
    }
}

TEST(Controller, ValidateGainsChecksCountAndFiniteness) {
    const std::vector<double> good{1, 2, 3}, short_{1, 2}, nan_{1, std::nan(""), 3};
    EXPECT_NO_THROW(validate_gains(controller_kind("stsmc"), good, "", "--gains"));
    EXPECT_THROW(validate_gains(controller_kind("stsmc"), short_, "", "--gains"), InputError);
    EXPECT_THROW(validate_gains(controller_kind("stsmc"), nan_, "", "--gains"), InputError);
}
