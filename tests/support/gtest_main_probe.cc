// Cases for gtest_main_test, which runs this binary with --gtest_filter: one passes, one skips
// with a reason, one fails. Not a CTest test itself (it fails on purpose).
#include <gtest/gtest.h>

TEST(Probe, Passes) { EXPECT_EQ(1 + 1, 2); }

TEST(Probe, Skips) { GTEST_SKIP() << "the probe's reason to skip"; }

TEST(Probe, Fails) { ADD_FAILURE() << "the probe's deliberate failure"; }
