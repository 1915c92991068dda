// The wire checks made before decoding a command message: every encoded message passes and is
// walked to its exact end, and each kind of malformed count or length is caught without
// allocating (a count of 2^31 in a short message would otherwise allocate gigabytes).
#include "sim_service/sim_protocol.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "bdrl/sim_batch_observation_t.hpp"
#include "support/sim_commands.h"

namespace bdrl::sim {
namespace {

using bdrl::testing::BatchCommand;
using bdrl::testing::Encode;
using bdrl::testing::ResetCommand;
using bdrl::testing::StepCommand;

// Writes a big-endian int32 at `offset`, as LCM encodes counts and lengths.
void PutInt32(std::vector<uint8_t>& bytes, size_t offset, int32_t value) {
  const auto u = static_cast<uint32_t>(value);
  for (size_t i = 0; i < 4; ++i) bytes.at(offset + i) = static_cast<uint8_t>(u >> (24 - 8 * i));
}

// fingerprint, utime, run_id length and bytes (with the NUL): where num_commands starts.
size_t CountOffset(const std::string& run) { return 8 + 8 + 4 + run.size() + 1; }

sim_batch_command_t MixedBatch(int count, const std::string& run) {
  std::vector<sim_command_t> commands;
  for (int i = 0; i < count; ++i) {
    sim_command_t c = i % 2 ? StepCommand(i, 7 + i, {0.1 * i, -0.5, 0.25, 1.0}, run)
                            : ResetCommand(i, 7 + i, 100 + i, run);
    c.utime = 1700000000000000 + i;
    c.u_model = 0.5f;
    commands.push_back(c);
  }
  return BatchCommand(commands, run);
}

TEST(SimProtocolTest, EncodedMessagesPassAndAreWalkedToTheirEnd) {
  for (const std::string run : {"r", "a-much-longer-run-name__sac__seed3__20240102", ""}) {
    for (int count : {1, 2, 17, kMaxBatchCommands}) {
      const auto bytes = Encode(MixedBatch(count, run));
      EXPECT_EQ(CheckBatchCommandWire(bytes.data(), static_cast<int>(bytes.size())),
                WireStatus::kOk)
          << count << " commands, run '" << run << "'";
    }
    for (const auto& command : {ResetCommand(3, 1, 2, run), StepCommand(3, 2, {1, 2, 3, 4}, run),
                                StepCommand(3, 2, {}, run)}) {
      const auto bytes = Encode(command);
      EXPECT_EQ(CheckCommandWire(bytes.data(), static_cast<int>(bytes.size())), WireStatus::kOk);
    }
  }
}

TEST(SimProtocolTest, BatchLengthsMustAccountForEveryByte) {
  const auto bytes = Encode(MixedBatch(3, "run"));
  const int size = static_cast<int>(bytes.size());
  EXPECT_EQ(CheckBatchCommandWire(bytes.data(), size - 1), WireStatus::kMalformed);
  std::vector<uint8_t> longer = bytes;
  longer.push_back(0);
  EXPECT_EQ(CheckBatchCommandWire(longer.data(), size + 1), WireStatus::kMalformed);
  // A lone command may carry trailing bytes, as its decoder accepts them.
  auto command = Encode(StepCommand(1, 1, {0, 0, 0, 0}));
  command.push_back(0);
  EXPECT_EQ(CheckCommandWire(command.data(), static_cast<int>(command.size())), WireStatus::kOk);
  EXPECT_EQ(CheckCommandWire(command.data(), static_cast<int>(command.size()) - 2),
            WireStatus::kMalformed);
}

TEST(SimProtocolTest, CountsOutOfRangeOrInconsistentAreMalformed) {
  const std::string run = "run";
  const auto bytes = Encode(MixedBatch(3, run));
  for (int32_t count : {0, -1, 2, 4, kMaxBatchCommands + 1, 0x7FFFFFFF}) {
    auto patched = bytes;
    PutInt32(patched, CountOffset(run), count);
    EXPECT_EQ(CheckBatchCommandWire(patched.data(), static_cast<int>(patched.size())),
              WireStatus::kMalformed)
        << "num_commands " << count;
  }
}

TEST(SimProtocolTest, ActionDimAndStringLengthsAreChecked) {
  const std::string run = "run";
  // One STEP command: its action_dim follows utime, run_id, 30 bytes of fixed fields and the
  // RESET labels: evaluation and eval_episode (8), the empty algorithm string (5), bayes (1).
  const auto bytes = Encode(BatchCommand({StepCommand(0, 1, {1, 2, 3, 4}, run)}, run));
  const size_t command = CountOffset(run) + 4;
  constexpr size_t kLabels = 8 + 5 + 1;
  const size_t action_dim = command + 8 + 4 + run.size() + 1 + 30 + kLabels;
  for (int32_t dim : {0x7FFFFFFF, -1, 5, 3}) {
    auto patched = bytes;
    PutInt32(patched, action_dim, dim);
    EXPECT_EQ(CheckBatchCommandWire(patched.data(), static_cast<int>(patched.size())),
              WireStatus::kMalformed)
        << "action_dim " << dim;
  }
  for (int32_t length : {0, -5, 0x7FFFFFFF}) {
    auto patched = bytes;
    PutInt32(patched, command + 8, length);  // the command's run_id
    EXPECT_EQ(CheckBatchCommandWire(patched.data(), static_cast<int>(patched.size())),
              WireStatus::kMalformed)
        << "run_id length " << length;
    patched = bytes;
    PutInt32(patched, 16, length);  // the batch's run_id
    EXPECT_EQ(CheckBatchCommandWire(patched.data(), static_cast<int>(patched.size())),
              WireStatus::kMalformed);
  }
  auto lone = Encode(StepCommand(0, 1, {1, 2, 3, 4}, run));
  PutInt32(lone, 8 + 8 + 4 + run.size() + 1 + 30 + kLabels, 0x7FFFFFFF);
  EXPECT_EQ(CheckCommandWire(lone.data(), static_cast<int>(lone.size())), WireStatus::kMalformed);
}

TEST(SimProtocolTest, WrongTypeShortAndOversizedMessages) {
  const auto command = Encode(ResetCommand(0, 1, 2));
  const auto batch = Encode(MixedBatch(2, "run"));
  EXPECT_EQ(CheckBatchCommandWire(command.data(), static_cast<int>(command.size())),
            WireStatus::kWrongType);
  EXPECT_EQ(CheckCommandWire(batch.data(), static_cast<int>(batch.size())), WireStatus::kWrongType);
  EXPECT_EQ(CheckBatchCommandWire(batch.data(), 5), WireStatus::kWrongType);
  EXPECT_EQ(CheckBatchCommandWire(batch.data(), 0), WireStatus::kWrongType);
  std::vector<uint8_t> huge(kMaxMessageBytes + 1, 0);
  std::memcpy(huge.data(), batch.data(), batch.size());
  EXPECT_EQ(CheckBatchCommandWire(huge.data(), static_cast<int>(huge.size())),
            WireStatus::kOversized);
  EXPECT_EQ(CheckCommandWire(huge.data(), static_cast<int>(huge.size())), WireStatus::kOversized);
}

TEST(SimProtocolTest, PeekBatchObservationCount) {
  sim_batch_observation_t reply;
  reply.run_id = "run";
  reply.num_observations = 2;
  reply.observations.resize(2);
  const auto bytes = Encode(reply);
  EXPECT_EQ(PeekBatchObservationCount(bytes.data(), static_cast<int>(bytes.size())), 2);
  auto patched = bytes;
  PutInt32(patched, CountOffset("run"), -3);
  EXPECT_EQ(PeekBatchObservationCount(patched.data(), static_cast<int>(patched.size())), -1);
  EXPECT_EQ(PeekBatchObservationCount(bytes.data(), 12), -1);
  const auto command = Encode(ResetCommand(0, 1, 2));
  EXPECT_EQ(PeekBatchObservationCount(command.data(), static_cast<int>(command.size())), -1);
}

}  // namespace
}  // namespace bdrl::sim
