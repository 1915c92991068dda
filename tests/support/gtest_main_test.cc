// The shared test main's exit code as CTest reads it (SKIP_RETURN_CODE 77): all passed is 0,
// passed and skipped is 77 (CTest: skipped) with each skip's reason in the output, and any
// failure is 1 (CTest: failed) even beside a skipped case. The rule itself is TestExitCode; the
// binary gtest_main_probe shows the main applies it.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <string>

#include "support/exit_code.h"

namespace bdrl::testing {
namespace {

TEST(TestExitCode, AFailureWinsOverSkips) {
  EXPECT_EQ(TestExitCode(0, 0, 0), kExitPassed);
  EXPECT_EQ(TestExitCode(0, 0, 3), kExitSkipped);
  EXPECT_EQ(TestExitCode(1, 1, 0), kExitFailed);
  EXPECT_EQ(TestExitCode(1, 1, 3), kExitFailed);
  EXPECT_EQ(TestExitCode(1, 0, 3), kExitFailed);  // a failure outside any test
  EXPECT_NE(kExitSkipped, kExitFailed);
}

struct ProbeRun {
  int exit_code = -1;
  std::string output;
};

// Runs the probe with `filter`; its exit code and output.
ProbeRun Probe(const std::string& filter) {
  const std::string command =
      std::string(BDRL_GTEST_MAIN_PROBE) + " --gtest_filter=" + filter + " 2>&1";
  ProbeRun run;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return run;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) run.output += buffer;
  const int status = pclose(pipe);
  if (WIFEXITED(status)) run.exit_code = WEXITSTATUS(status);
  return run;
}

TEST(GtestMain, PassedIsZero) {
  const ProbeRun run = Probe("Probe.Passes");
  EXPECT_EQ(run.exit_code, kExitPassed) << run.output;
  EXPECT_NE(run.output.find("[ RESULT   ] 1 passed, 0 skipped, 0 failed"), std::string::npos)
      << run.output;
}

TEST(GtestMain, PassedAndSkippedIsSkippedWithTheReason) {
  const ProbeRun run = Probe("Probe.Passes:Probe.Skips");
  EXPECT_EQ(run.exit_code, kExitSkipped) << run.output;
  EXPECT_NE(run.output.find("[ SKIP WHY ] Probe.Skips: the probe's reason to skip"),
            std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("1 passed, 1 skipped, 0 failed"), std::string::npos) << run.output;
}

TEST(GtestMain, AFailureBesideASkipIsFailed) {
  const ProbeRun run = Probe("Probe.*");
  EXPECT_EQ(run.exit_code, kExitFailed) << run.output;
  EXPECT_NE(run.output.find("1 passed, 1 skipped, 1 failed"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("the probe's reason to skip"), std::string::npos) << run.output;
  EXPECT_EQ(Probe("Probe.Fails").exit_code, kExitFailed);
}

}  // namespace
}  // namespace bdrl::testing
