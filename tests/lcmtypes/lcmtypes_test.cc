// Golden fingerprints of every LCM type: a changed field changes the fingerprint, and every
// peer (lcm-spy, logs, older processes) would stop decoding. Change a type on purpose, then
// update its line here and say so in docs/messages.md.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "bdrl/policy_snapshot_t.hpp"
#include "bdrl/record_ack_t.hpp"
#include "bdrl/sim_batch_command_t.hpp"
#include "bdrl/sim_batch_observation_t.hpp"
#include "bdrl/sim_command_t.hpp"
#include "bdrl/sim_observation_t.hpp"
#include "bdrl/sim_state_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "bdrl/video_t.hpp"
#include "lcmtypes/lcm_validate.h"

namespace {

// Encodes a default message and returns the big-endian fingerprint in its first 8 bytes.
template <typename Msg>
uint64_t EncodedFingerprint() {
  Msg msg{};
  std::vector<uint8_t> buffer(static_cast<size_t>(msg.getEncodedSize()));
  EXPECT_EQ(msg.encode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  uint64_t fingerprint = 0;
  for (int i = 0; i < 8; ++i) fingerprint = (fingerprint << 8) | buffer[static_cast<size_t>(i)];
  return fingerprint;
}

struct TypeInfo {
  uint64_t golden;
  uint64_t hash;
  uint64_t encoded;
};

std::map<std::string, TypeInfo> AllTypes() {
  std::map<std::string, TypeInfo> types;
  types["episode_data_t"] = {0x612cbf6a6933ffa8ULL,
                             static_cast<uint64_t>(bdrl::episode_data_t::getHash()),
                             EncodedFingerprint<bdrl::episode_data_t>()};
  types["episode_summary_t"] = {0xef0cebd925c52364ULL,
                                static_cast<uint64_t>(bdrl::episode_summary_t::getHash()),
                                EncodedFingerprint<bdrl::episode_summary_t>()};
  types["evaluation_result_t"] = {0xa524dcaf8edb8d60ULL,
                                  static_cast<uint64_t>(bdrl::evaluation_result_t::getHash()),
                                  EncodedFingerprint<bdrl::evaluation_result_t>()};
  types["heartbeat_t"] = {0x90169126a1b118faULL,
                          static_cast<uint64_t>(bdrl::heartbeat_t::getHash()),
                          EncodedFingerprint<bdrl::heartbeat_t>()};
  types["record_ack_t"] = {0x66f6a5d28e8ce87fULL,
                           static_cast<uint64_t>(bdrl::record_ack_t::getHash()),
                           EncodedFingerprint<bdrl::record_ack_t>()};
  types["sim_batch_command_t"] = {0x231921c8acd0f817ULL,
                                  static_cast<uint64_t>(bdrl::sim_batch_command_t::getHash()),
                                  EncodedFingerprint<bdrl::sim_batch_command_t>()};
  types["sim_batch_observation_t"] = {
      0x0219f802b8049ccbULL, static_cast<uint64_t>(bdrl::sim_batch_observation_t::getHash()),
      EncodedFingerprint<bdrl::sim_batch_observation_t>()};
  types["sim_command_t"] = {0x5b4ca65ff13b1732ULL,
                            static_cast<uint64_t>(bdrl::sim_command_t::getHash()),
                            EncodedFingerprint<bdrl::sim_command_t>()};
  types["sim_observation_t"] = {0xaffac630a863a586ULL,
                                static_cast<uint64_t>(bdrl::sim_observation_t::getHash()),
                                EncodedFingerprint<bdrl::sim_observation_t>()};
  types["sim_state_t"] = {0xf66e924d1deddac3ULL,
                          static_cast<uint64_t>(bdrl::sim_state_t::getHash()),
                          EncodedFingerprint<bdrl::sim_state_t>()};
  types["training_stats_t"] = {0x2564228a3b236f29ULL,
                               static_cast<uint64_t>(bdrl::training_stats_t::getHash()),
                               EncodedFingerprint<bdrl::training_stats_t>()};
  types["uncertainty_reply_t"] = {0xb1550c6f9ea9733fULL,
                                  static_cast<uint64_t>(bdrl::uncertainty_reply_t::getHash()),
                                  EncodedFingerprint<bdrl::uncertainty_reply_t>()};
  types["uncertainty_request_t"] = {0xf7c51bc4288dba53ULL,
                                    static_cast<uint64_t>(bdrl::uncertainty_request_t::getHash()),
                                    EncodedFingerprint<bdrl::uncertainty_request_t>()};
  types["policy_snapshot_t"] = {0x288ac7eb9387e70eULL,
                                static_cast<uint64_t>(bdrl::policy_snapshot_t::getHash()),
                                EncodedFingerprint<bdrl::policy_snapshot_t>()};
  types["video_t"] = {0xb66f258a07cee300ULL, static_cast<uint64_t>(bdrl::video_t::getHash()),
                      EncodedFingerprint<bdrl::video_t>()};
  return types;
}

TEST(LcmTypesTest, FingerprintsMatchGolden) {
  for (const auto& [name, info] : AllTypes()) {
    EXPECT_EQ(info.hash, info.golden) << name << " changed: update the golden value on purpose";
    EXPECT_EQ(info.encoded, info.golden) << name << ": encoded fingerprint differs";
  }
}

TEST(LcmTypesTest, EveryLcmFileIsPinned) {
  const auto types = AllTypes();
  std::set<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(BDRL_SOURCE_DIR "/lcmtypes")) {
    if (entry.path().extension() == ".lcm") files.insert(entry.path().stem().string());
  }
  EXPECT_EQ(files.size(), types.size());
  for (const auto& file : files) EXPECT_TRUE(types.count(file)) << file << " has no golden";
}

TEST(LcmTypesTest, FingerprintsAreDistinct) {
  // lcm-spy looks types up by fingerprint, not channel: two equal ones would be confused.
  std::set<uint64_t> seen;
  for (const auto& [name, info] : AllTypes()) EXPECT_TRUE(seen.insert(info.golden).second) << name;
}

TEST(LcmTypesTest, SpyJarHoldsEveryType) {
  const std::string command = "jar tf " BDRL_BINARY_DIR "/bdrl_lcmtypes.jar";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  ASSERT_NE(pipe, nullptr);
  std::set<std::string> entries;
  std::array<char, 512> line{};
  while (fgets(line.data(), static_cast<int>(line.size()), pipe.get()) != nullptr) {
    std::string entry(line.data());
    while (!entry.empty() && (entry.back() == '\n' || entry.back() == '\r')) entry.pop_back();
    entries.insert(entry);
  }
  for (const auto& [name, info] : AllTypes()) {
    EXPECT_TRUE(entries.count("bdrl/" + name + ".class")) << name << " missing from the jar";
  }
}

// lcm-spy decodes with the Java classes of bdrl_lcmtypes.jar; they read a message's fields and
// ignore what follows, so a message with a tag trailer (common/message_tag.h) decodes as before.
TEST(LcmTypesTest, JavaDecodersIgnoreTheTagTrailer) {
  bdrl::heartbeat_t beat;
  beat.run_id = "run";
  beat.service = "bdrl-sim";
  beat.instance = "envs 0-1";
  beat.message = "ok";
  beat.num_counters = 1;
  beat.counter_names = {"bad_tag"};
  beat.counter_values = {17};
  std::vector<uint8_t> bytes(static_cast<size_t>(beat.getEncodedSize()));
  ASSERT_EQ(beat.encode(bytes.data(), 0, static_cast<int>(bytes.size())),
            static_cast<int>(bytes.size()));
  bytes.insert(bytes.end(), std::begin(bdrl::lcm_wire::kTagMagic),
               std::end(bdrl::lcm_wire::kTagMagic));
  bytes.insert(bytes.end(), bdrl::lcm_wire::kTagBytes, 0xab);
  const std::string dir = ::testing::TempDir() + "/lcmtypes_java";
  std::filesystem::create_directories(dir);
  {
    FILE* out = std::fopen((dir + "/beat.bin").c_str(), "wb");
    ASSERT_NE(out, nullptr);
    std::fwrite(bytes.data(), 1, bytes.size(), out);
    std::fclose(out);
    FILE* java = std::fopen((dir + "/Decode.java").c_str(), "w");
    ASSERT_NE(java, nullptr);
    std::fputs(
        "public class Decode {\n"
        "  public static void main(String[] a) throws Exception {\n"
        "    byte[] b = java.nio.file.Files.readAllBytes(java.nio.file.Paths.get(a[0]));\n"
        "    bdrl.heartbeat_t h = new bdrl.heartbeat_t(b);\n"
        "    System.out.println(h.service + \" \" + h.counter_names[0] + \"=\" + "
        "h.counter_values[0]);\n"
        "  }\n"
        "}\n",
        java);
    std::fclose(java);
  }
  const std::string command = "java -cp /usr/share/java/lcm.jar:" BDRL_BINARY_DIR
                              "/bdrl_lcmtypes.jar " +
                              dir + "/Decode.java " + dir + "/beat.bin 2>&1";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  ASSERT_NE(pipe, nullptr);
  std::string output;
  std::array<char, 512> line{};
  while (fgets(line.data(), static_cast<int>(line.size()), pipe.get()) != nullptr) {
    output += line.data();
  }
  EXPECT_EQ(output, "bdrl-sim bad_tag=17\n");
}

TEST(LcmTypesTest, ObservationRoundTripIsExact) {
  bdrl::sim_observation_t msg;
  msg.run_id = "run";
  msg.seq = 7;
  msg.obs_dim = 3;
  msg.observation = {0.1, -2.5e-7, 1.0 / 3.0};
  msg.achieved_goal[2] = 0.4247;
  std::vector<uint8_t> buffer(static_cast<size_t>(msg.getEncodedSize()));
  ASSERT_GT(msg.encode(buffer.data(), 0, static_cast<int>(buffer.size())), 0);
  bdrl::sim_observation_t back;
  ASSERT_GT(back.decode(buffer.data(), 0, static_cast<int>(buffer.size())), 0);
  EXPECT_EQ(back.observation, msg.observation);
  EXPECT_EQ(back.achieved_goal[2], 0.4247);
  // A truncated buffer must fail to decode, not read past the end.
  EXPECT_LT(back.decode(buffer.data(), 0, static_cast<int>(buffer.size()) - 1), 0);
}

}  // namespace
