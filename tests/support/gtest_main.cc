// main() of every test binary: GoogleTest's, with the exit code of exit_code.h (77 when cases
// were skipped and none failed) and, at the end, one line per skipped case with its reason, so
// that a skip in CTest's log always says why.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "support/exit_code.h"

namespace {

class SkipReasons : public ::testing::EmptyTestEventListener {
 public:
  void OnTestEnd(const ::testing::TestInfo& info) override {
    const ::testing::TestResult& result = *info.result();
    if (!result.Skipped()) return;
    std::string reason;
    for (int i = 0; i < result.total_part_count(); ++i) {
      const ::testing::TestPartResult& part = result.GetTestPartResult(i);
      if (part.skipped() && part.message() != nullptr) reason += part.message();
    }
    if (reason.empty()) reason = "(no reason given)";
    skipped_.push_back(std::string(info.test_suite_name()) + "." + info.name() + ": " + reason);
  }

  void OnTestProgramEnd(const ::testing::UnitTest& unit) override {
    for (const std::string& line : skipped_) std::printf("[ SKIP WHY ] %s\n", line.c_str());
    std::printf("[ RESULT   ] %d passed, %d skipped, %d failed\n", unit.successful_test_count(),
                unit.skipped_test_count(), unit.failed_test_count());
    std::fflush(stdout);
  }

 private:
  std::vector<std::string> skipped_;
};

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::UnitTest& unit = *::testing::UnitTest::GetInstance();
  unit.listeners().Append(new SkipReasons);  // owned by the listener list
  const int status = RUN_ALL_TESTS();
  return bdrl::testing::TestExitCode(status, unit.failed_test_count(), unit.skipped_test_count());
}
