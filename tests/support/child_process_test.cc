// The multi-process tests' child: its output files, its environment, and the bounded stop.
#include "support/child_process.h"
#include "support/read_file.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace bdrl::testing {
namespace {

TEST(ChildProcess, SeparateFilesAndTheEnvironmentOverTheTests) {
  setenv("BDRL_CHILD_KEPT", "parent", 1);
  setenv("BDRL_CHILD_OVERRIDDEN", "parent", 1);
  const std::string out = ::testing::TempDir() + "/child_out.txt";
  const std::string err = ::testing::TempDir() + "/child_err.txt";
  ChildProcess child({"/bin/sh", "-c",
                      "echo \"out $BDRL_CHILD_KEPT $BDRL_CHILD_OVERRIDDEN $BDRL_CHILD_NEW\"; "
                      "echo err >&2; exit 3"},
                     ChildOptions{err, out, {"BDRL_CHILD_OVERRIDDEN=child", "BDRL_CHILD_NEW=new"}});
  int status = 0;
  ASSERT_TRUE(child.WaitExit(30.0, &status));
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3);
  EXPECT_EQ(ReadFile(out), "out parent child new\n");
  EXPECT_EQ(ReadFile(err), "err\n");
}

TEST(ChildProcess, OnePathTakesBothStreamsInOrder) {
  const std::string log = ::testing::TempDir() + "/child_both.txt";
  ChildProcess child({"/bin/sh", "-c", "echo one; echo two >&2; echo three"},
                     ChildOptions{log, log, {}});
  int status = 0;
  ASSERT_TRUE(child.WaitExit(30.0, &status));
  EXPECT_EQ(ReadFile(log), "one\ntwo\nthree\n");
}

TEST(ChildProcess, StopSendsTheSignalThenKillsAChildThatIgnoresIt) {
  ChildProcess obeys({"/bin/sh", "-c", "exec sleep 30"});
  int status = obeys.Stop(SIGINT, 20.0);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGINT);
  EXPECT_FALSE(obeys.running());

  // An ignored disposition survives exec, so sleep never sees the SIGINT; the bound kills it.
  const std::string ready = ::testing::TempDir() + "/child_ready.txt";
  std::remove(ready.c_str());  // a file left by an earlier run would read as ready at once
  ChildProcess ignores({"/bin/sh", "-c", "trap '' INT; echo ready; exec sleep 30"},
                       ChildOptions{"", ready, {}});
  ASSERT_TRUE(ignores.WaitForText(ready, "ready\n", 30.0));
  status = ignores.Stop(SIGINT, 0.3);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGKILL);
}

}  // namespace
}  // namespace bdrl::testing
