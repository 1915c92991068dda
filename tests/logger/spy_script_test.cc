// scripts/spy.sh --check: the lcm-spy launch finds the project's types
// through CLASSPATH, without opening a window.
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/logger/tmux.h"

namespace bdrl::logger {
namespace {

TEST(SpyScriptTest, ClassDiscoveryFindsEveryBdrlType) {
  if (testing::Shell("command -v java").empty()) GTEST_SKIP() << "java is not installed";
  int status = 0;
  const std::string output =
      testing::Shell("BDRL_BUILD_DIR=" BDRL_BINARY_DIR
                     " LCM_DEFAULT_URL=udpm://239.255.76.67:7667?ttl=0 " BDRL_SOURCE_DIR
                     "/scripts/spy.sh --check 2>&1",
                     &status);
  EXPECT_EQ(status, 0) << output;
  int types = 0;
  for (const auto& entry : std::filesystem::directory_iterator(BDRL_SOURCE_DIR "/lcmtypes")) {
    if (entry.path().extension() == ".lcm") ++types;
  }
  EXPECT_NE(output.find("finds " + std::to_string(types) + " bdrl types"), std::string::npos)
      << output;
  EXPECT_NE(output.find("URL udpm://239.255.76.67:7667?ttl=0"), std::string::npos) << output;
}

}  // namespace
}  // namespace bdrl::logger
