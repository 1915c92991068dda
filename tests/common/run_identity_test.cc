#include "common/run_identity.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace bdrl {
namespace {

TEST(RunIdentity, OneNameFormat) {
  EXPECT_EQ(MakeRunName("FetchPush", "sac", true, 7, "20240102-030405"),
            "FetchPush__sac_bayes__7__20240102-030405");
  EXPECT_EQ(MakeRunName("FetchReach", "td3", false, 1, ""), "FetchReach__td3__1");
  EXPECT_EQ(MakeRunName("FetchReach", "sac", false, 1, "eval300"), "FetchReach__sac__1__eval300");
  EXPECT_THROW(MakeRunName("", "sac", false, 1, ""), std::invalid_argument);
  EXPECT_THROW(MakeRunName("FetchReach", "sac", false, 1, "a__b"), std::invalid_argument);
  EXPECT_THROW(MakeRunName("FetchReach", "sac", false, 1, "../x"), std::invalid_argument);
}

TEST(RunIdentity, StampIsUtc) {
  EXPECT_EQ(RunStamp(0), "19700101-000000");
  EXPECT_EQ(RunStamp(1704164645), "20240102-030405");
}

TEST(RunIdentity, Fnv1a64KnownValues) {
  EXPECT_EQ(Fnv1a64Hex(""), "cbf29ce484222325");
  EXPECT_EQ(Fnv1a64Hex("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(Fnv1a64Hex("foobar"), "85944171f73967e8");
}

TEST(RunIdentity, WriteFileAtomicallyReplacesTheFile) {
  const std::string path = ::testing::TempDir() + "/run_identity_atomic.yaml";
  WriteFileAtomically(path, "a: 1\nb: 2\n");
  WriteFileAtomically(path, "a: 3\n");
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(), "a: 3\n");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_THROW(WriteFileAtomically("/nonexistent-dir/x.yaml", "x"), std::runtime_error);
}

TEST(RunIdentity, GitRevisionIsSet) {
  const std::string rev = GitRevision();
  ASSERT_FALSE(rev.empty());
  // A 40-digit commit (optionally -dirty) in a checkout, "unknown" elsewhere.
  if (rev != "unknown") {
    ASSERT_GE(rev.size(), 40u) << rev;
    EXPECT_EQ(rev.substr(0, 40).find_first_not_of("0123456789abcdef"), std::string::npos) << rev;
    EXPECT_TRUE(rev.size() == 40 || rev.substr(40) == "-dirty") << rev;
  }
}

}  // namespace
}  // namespace bdrl
