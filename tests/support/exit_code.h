// The exit code of a test binary as CTest reads it (SKIP_RETURN_CODE 77 on every test): a
// failure anywhere wins, so a skipped case never hides a failing one in the same binary; a
// binary whose cases all passed or skipped, with at least one skipped, is reported skipped.
#pragma once

namespace bdrl::testing {

constexpr int kExitPassed = 0;
constexpr int kExitFailed = 1;
constexpr int kExitSkipped = 77;  // CTest's SKIP_RETURN_CODE for every test (tests/CMakeLists.txt)

// `gtest_status`: RUN_ALL_TESTS()'s result, non-zero also for failures outside any test (an
// environment's SetUp, a suite's SetUpTestSuite).
constexpr int TestExitCode(int gtest_status, int failed, int skipped) {
  if (gtest_status != 0 || failed > 0) return kExitFailed;
  return skipped > 0 ? kExitSkipped : kExitPassed;
}

}  // namespace bdrl::testing
