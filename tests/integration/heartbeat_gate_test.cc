// HeartbeatGate: the launcher's checks of a heartbeat that claims a child's pid when tags are
// off: the run's id, the child's service name, and nothing going backwards.
#include "launcher/heartbeat_gate.h"

#include <gtest/gtest.h>

namespace bdrl::launcher {
namespace {

heartbeat_t Beat(int64_t seq, double uptime, int64_t steps) {
  heartbeat_t b;
  b.run_id = "run";
  b.service = "bdrl-sim";
  b.pid = 42;
  b.seq = seq;
  b.uptime_s = uptime;
  b.num_counters = 1;
  b.counter_names = {"steps"};
  b.counter_values = {steps};
  return b;
}

using Verdict = HeartbeatGate::Verdict;

TEST(HeartbeatGateTest, GenuineBeatsPass) {
  HeartbeatGate gate;
  EXPECT_EQ(gate.Check(Beat(0, 0.0, 0), "run", "bdrl-sim"), Verdict::kAccepted);
  EXPECT_EQ(gate.Check(Beat(1, 1.0, 10), "run", "bdrl-sim"), Verdict::kAccepted);
  EXPECT_EQ(gate.Check(Beat(2, 2.0, 10), "run", ""), Verdict::kAccepted);
  EXPECT_EQ(gate.rejected(), 0);
}

// A forged beat with the sim's pid but a guessed seq, a replayed one, or another run's or
// service's: rejected and counted; the genuine beats after it still pass.
TEST(HeartbeatGateTest, ForgedBeatsWithAChildsPidAreRejected) {
  HeartbeatGate gate;
  EXPECT_EQ(gate.Check(Beat(5, 5.0, 50), "run", "bdrl-sim"), Verdict::kAccepted);
  EXPECT_EQ(gate.Check(Beat(0, 0.0, 0), "run", "bdrl-sim"), Verdict::kBackwards);
  EXPECT_EQ(gate.Check(Beat(5, 5.0, 50), "run", "bdrl-sim"), Verdict::kBackwards);  // replayed
  EXPECT_EQ(gate.Check(Beat(9, 4.0, 50), "run", "bdrl-sim"), Verdict::kBackwards);  // uptime
  EXPECT_EQ(gate.Check(Beat(9, 9.0, 49), "run", "bdrl-sim"), Verdict::kBackwards);  // counter
  heartbeat_t other_run = Beat(9, 9.0, 60);
  other_run.run_id = "other";
  EXPECT_EQ(gate.Check(other_run, "run", "bdrl-sim"), Verdict::kWrongRun);
  heartbeat_t other_service = Beat(9, 9.0, 60);
  other_service.service = "bdrl-render";
  EXPECT_EQ(gate.Check(other_service, "run", "bdrl-sim"), Verdict::kWrongService);
  EXPECT_EQ(gate.rejected(), 6);
  EXPECT_EQ(gate.Check(Beat(6, 6.0, 60), "run", "bdrl-sim"), Verdict::kAccepted);
}

TEST(HeartbeatGateTest, ARestartedChildStartsAfresh) {
  HeartbeatGate gate;
  EXPECT_EQ(gate.Check(Beat(5, 5.0, 50), "run", "bdrl-sim"), Verdict::kAccepted);
  gate.Forget(42);
  EXPECT_EQ(gate.Check(Beat(0, 0.0, 0), "run", "bdrl-sim"), Verdict::kAccepted);
}

// bdrl-uncertainty rolls its state back when the agent resumed from an older checkpoint: the beat
// that raises rolled_back_episodes may lower its other counters; no other beat may, and the
// rollback count itself never falls.
TEST(HeartbeatGateTest, ADeclaredRollBackMayLowerCounters) {
  const auto beat = [](int64_t seq, int64_t held, int64_t rolled) {
    heartbeat_t b = Beat(seq, static_cast<double>(seq), held);
    b.counter_names = {"episodes_held", "rolled_back_episodes"};
    b.counter_values = {held, rolled};
    b.num_counters = 2;
    return b;
  };
  HeartbeatGate gate;
  EXPECT_EQ(gate.Check(beat(1, 111, 0), "run", "bdrl-sim"), Verdict::kAccepted);
  EXPECT_EQ(gate.Check(beat(2, 100, 0), "run", "bdrl-sim"), Verdict::kBackwards);  // undeclared
  EXPECT_EQ(gate.Check(beat(3, 100, 11), "run", "bdrl-sim"), Verdict::kAccepted);
  EXPECT_EQ(gate.Check(beat(4, 102, 11), "run", "bdrl-sim"), Verdict::kAccepted);
  EXPECT_EQ(gate.Check(beat(5, 90, 11), "run", "bdrl-sim"), Verdict::kBackwards);
  EXPECT_EQ(gate.Check(beat(6, 102, 5), "run", "bdrl-sim"), Verdict::kBackwards);  // count fell
}

}  // namespace
}  // namespace bdrl::launcher
