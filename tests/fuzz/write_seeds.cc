// Writes the fuzzers' seed corpora: each file is a selector byte followed by a message, valid
// ones of every type and the hostile encodings that crashed or stalled the services before
// received bytes were validated. Usage: bdrl-fuzz-seeds <dir>; makes <dir>/<fuzzer>/.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "lcmtypes/sample_messages.h"
#include "support/lcm_encode.h"

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<uint8_t>;

void Write(const fs::path& dir, const std::string& name, uint8_t selector, const Bytes& message) {
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary);
  out.put(static_cast<char>(selector));
  out.write(reinterpret_cast<const char*>(message.data()),
            static_cast<std::streamsize>(message.size()));
}

template <typename Msg>
Bytes Encode(const Msg& m) {
  return bdrl::testing::Encode(m);
}

// A beat whose error counters are the extremes of int64: summing them overflowed the dashboard's
// error total before it saturated.
bdrl::heartbeat_t ExtremeCounterBeat() {
  bdrl::heartbeat_t b = bdrl::samples::Heartbeat();
  b.counter_names = {"decode_error", "bad_tag", "timeouts", "stale_seq"};
  b.counter_values = {INT64_MIN, INT64_MIN / 2 - 1, INT64_MAX, INT64_MAX / 2 + 1};
  b.num_counters = 4;
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <dir>\n", argv[0]);
    return 2;
  }
  namespace s = bdrl::samples;
  const fs::path root = argv[1];
  // lcm_messages: selector = type number of fuzz/message_types.h.
  const fs::path m = root / "lcm_messages";
  Write(m, "episode_data", 0, Encode(s::EpisodeData(3, 10, 4)));
  Write(m, "episode_summary", 1, Encode(s::Summary()));
  Write(m, "evaluation", 2, Encode(s::Evaluation()));
  Write(m, "heartbeat", 3, Encode(s::Heartbeat()));
  Write(m, "policy_snapshot", 4, Encode(s::PolicySnapshot(10, 3, 4, 8)));
  Write(m, "record_ack", 5, Encode(s::RecordAck()));
  Write(m, "batch_command", 6, Encode(s::BatchCommand(2)));
  Write(m, "batch_observation", 7, Encode(s::BatchObservation(2)));
  Write(m, "command", 8, Encode(s::Command(0, 4)));
  Write(m, "observation", 9, Encode(s::Observation(0, 10)));
  Write(m, "state", 10, Encode(s::State()));
  Write(m, "training", 11, Encode(s::Training()));
  Write(m, "reply", 12, Encode(s::Reply()));
  Write(m, "request", 13, Encode(s::Request("run", 2, 13, 4)));
  Write(m, "video", 14, Encode(s::Video()));
  Write(m, "hostile_request_string_length", 13, s::HostileRequestStringLength());
  Write(m, "hostile_request_num_envs", 13, s::HostileRequestNumEnvs());
  Write(m, "hostile_episode_num_states", 0, s::HostileEpisodeNumStates());
  // uncertainty: 0 request, 1 episode data, 2 policy snapshot.
  const fs::path u = root / "uncertainty";
  Write(u, "request", 0, Encode(s::Request("", 2, 13, 4)));
  Write(u, "episode", 1, Encode(s::EpisodeData(5, 10, 4)));
  Write(u, "snapshot", 2, Encode(s::PolicySnapshot(10, 3, 4, 8)));
  Write(u, "hostile_request_string_length", 0, s::HostileRequestStringLength());
  Write(u, "hostile_request_num_envs", 0, s::HostileRequestNumEnvs());
  Write(u, "hostile_episode_num_states", 1, s::HostileEpisodeNumStates());
  // sim: 0 SIM_COMMAND_BATCH, 1 SIM_COMMAND.
  const fs::path sim = root / "sim";
  Write(sim, "batch", 0, Encode(s::BatchCommand(2)));
  Write(sim, "command", 1, Encode(s::Command(0, 4)));
  // logger: selector = channel number of logger_fuzz.cc.
  const fs::path l = root / "logger";
  Write(l, "episode", 0, Encode(s::Summary()));
  Write(l, "evaluation", 1, Encode(s::Evaluation()));
  Write(l, "training", 2, Encode(s::Training()));
  Write(l, "heartbeat", 4, Encode(s::Heartbeat()));
  Write(l, "video", 5, Encode(s::Video()));
  Write(l, "request", 9, Encode(s::Request("fuzz-run", 2, 13, 4)));
  Write(l, "episode_data", 11, Encode(s::EpisodeData(3, 10, 4)));
  Write(l, "hostile_request_string_length", 9, s::HostileRequestStringLength());
  Write(l, "hostile_episode_num_states", 11, s::HostileEpisodeNumStates());
  Write(l, "extreme_counters", 4, Encode(ExtremeCounterBeat()));
  // agent: 0 BAYES_UNCERTAINTY, 1 SIM_OBSERVATION_BATCH.
  const fs::path a = root / "agent";
  Write(a, "reply", 0, Encode(s::Reply()));
  Write(a, "batch_observation", 1, Encode(s::BatchObservation(2)));
  // launcher: HEARTBEAT for one of five services.
  const fs::path h = root / "launcher";
  Write(h, "heartbeat", 0, Encode(s::Heartbeat()));
  Write(h, "extreme_counters", 0, Encode(ExtremeCounterBeat()));
  return 0;
}
