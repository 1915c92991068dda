// The command lines of bdrl-uncertainty, bdrl-render and bdrl-launch, run as the real
// programs: an unknown option or a bad value stops the start with a non-zero exit status, and
// standard error names the option (or, for the agent's options that bdrl-launch passes on,
// the key). Each program is started under `timeout`, so one that wrongly accepts its options
// and keeps running is stopped and the case fails on its exit status.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "support/read_file.h"

namespace bdrl {
namespace {

using bdrl::testing::ReadFile;

const std::string kUncertainty = BDRL_BINARY_DIR "/uncertainty_service/bdrl-uncertainty";
const std::string kRender = BDRL_BINARY_DIR "/render_service/bdrl-render";
const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";

struct Outcome {
  int status = -1;  // exit status; -1: killed by a signal
  std::string err;  // standard error
};

// Runs `program args` on the in-process LCM bus, stdin from /dev/null, for at most 20 s.
Outcome RunProgram(const std::string& program, const std::string& args) {
  const std::string out = ::testing::TempDir() + "/service_options.stdout";
  const std::string err = ::testing::TempDir() + "/service_options.stderr";
  const std::string cmd = "LCM_DEFAULT_URL=memq:// timeout -s KILL 20 " + program + " " + args +
                          " < /dev/null > " + out + " 2> " + err;
  const int status = std::system(cmd.c_str());
  Outcome o;
  o.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.err = ReadFile(err);
  return o;
}

struct Case {
  std::string args;
  std::string named;  // what stderr must contain
};

void ExpectRejected(const std::string& program, const std::vector<Case>& cases) {
  for (const Case& c : cases) {
    const Outcome o = RunProgram(program, c.args);
    // 124/137: `timeout` stopped a program that had started.
    EXPECT_NE(o.status, 0) << c.args;
    EXPECT_NE(o.status, -1) << c.args;
    EXPECT_NE(o.status, 124) << c.args;
    EXPECT_NE(o.status, 137) << c.args;
    EXPECT_NE(o.err.find(c.named), std::string::npos)
        << c.args << ": stderr does not name " << c.named << ":\n"
        << o.err;
  }
}

TEST(ServiceOptionsTest, UncertaintyRejectsUnknownOptionsAndBadValuesNamingThem) {
  ExpectRejected(kUncertainty, {
                                   {"--no-such-option", "--no-such-option"},
                                   {"--mc-samples 0", "--mc-samples"},
                                   {"--mc-samples many", "--mc-samples"},
                                   {"--dropout 0.99", "--dropout"},
                                   {"--state-dim 2", "--state-dim"},
                                   {"--hidden", "--hidden"},
                                   {"--task FetchNothing", "--task"},
                                   {"--task FetchNothing --state-dim 13", "--task"},
                                   {"--serve-cpus 3-x", "--serve-cpus"},
                                   {"--lockstep --updates-per-episode 0", "--updates-per-episode"},
                                   {"--stats-every 0", "--stats-every"},
                               });
}

TEST(ServiceOptionsTest, RenderRejectsUnknownOptionsAndBadValuesNamingThem) {
  ExpectRejected(kRender, {
                              {"--no-such-option", "--no-such-option"},
                              {"--width 8", "--width"},
                              {"--width 481", "--width"},
                              {"--height 481", "--height"},
                              {"--fps 0", "--fps"},
                              {"--nice 40", "--nice"},
                              {"--max-queue 0", "--max-queue"},
                              {"--max-queue lots", "--max-queue"},
                          });
}

// --print-run-name: a launch that gets past its options prints the name and exits 0 without
// starting a service, so every accepted case would fail here on its status at once.
TEST(ServiceOptionsTest, LaunchRejectsBadValuesAndTheAgentsUnknownOptionsNamingThem) {
  const std::string base = "--print-run-name --config " + kConfig + " ";
  ExpectRejected(kLaunch, {
                              {base + "--sims 0", "--sims"},
                              {base + "--sims two", "--sims"},
                              {base + "--max-restarts -1", "--max-restarts"},
                              {base + "--restart-delay -1", "--restart-delay"},
                              {base + "--hang-timeout -5", "--hang-timeout"},
                              {base + "--heartbeat-timeout 0", "--heartbeat-timeout"},
                              {base + "--drain-timeout -1", "--drain-timeout"},
                              {base + "--progress 0", "--progress"},
                              {base + "--cpus 2-x", "--cpus"},
                              // Passed on to bdrl-agent, whose refusal stops the launch.
                              {base + "--no-such-option", "--no-such-option"},
                              {base + "--set sac.gama=0.9", "'sac.gama'"},
                              {base + "--set sac.gamma=high", "'sac.gamma'"},
                          });
  // The same command line without the bad option is accepted.
  const Outcome good = RunProgram(kLaunch, base);
  EXPECT_EQ(good.status, 0) << good.err;
}

}  // namespace
}  // namespace bdrl
