// The generated wire validators (lcmtypes/lcm_validate.h): every type's valid encoding passes
// and decodes; every hostile length, count, truncation, fingerprint and trailing byte is
// rejected before lcm-gen's decoder sees it; random mutations never crash validate-then-decode.
// The death tests show what the generated decoder alone does with the same bytes.
#include "lcmtypes/lcm_validate.h"

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <algorithm>

#include <climits>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "lcmtypes/sample_messages.h"

namespace bdrl {
namespace {

using samples::PutInt32;
using testing::Encode;

struct Field {
  lcm_wire::FieldKind kind;
  size_t offset;
  size_t bytes;
  int64_t max;
};

struct Recorder : lcm_wire::FieldTracer {
  void OnField(lcm_wire::FieldKind kind, size_t offset, size_t bytes, int64_t max) override {
    fields.push_back({kind, offset, bytes, max});
  }
  std::vector<Field> fields;
};

// One type under test: its valid sample's bytes and its validate / decode entry points.
struct Case {
  std::string name;
  std::vector<uint8_t> bytes;
  std::function<LcmCheck(const void*, size_t, lcm_wire::FieldTracer*)> validate;
  std::function<LcmCheck(const void*, size_t)> decode;  // DecodeLcm into a fresh message
  std::function<int(const void*, size_t)> raw_decode;   // the generated decoder alone
};

template <typename Msg>
Case MakeCase(const Msg& msg) {
  Case c;
  c.name = Msg::getTypeName();
  c.bytes = Encode(msg);
  c.validate = [](const void* data, size_t size, lcm_wire::FieldTracer* tracer) {
    return ValidateLcm<Msg>(data, size, tracer);
  };
  c.decode = [](const void* data, size_t size) {
    Msg out;
    return DecodeLcm(data, size, &out);
  };
  c.raw_decode = [](const void* data, size_t size) {
    Msg out;
    return out.decode(data, 0, static_cast<int>(size));
  };
  return c;
}

std::vector<Case> AllCases() {
  return {MakeCase(samples::EpisodeData(5, 10, 4)),
          MakeCase(samples::Summary()),
          MakeCase(samples::Evaluation()),
          MakeCase(samples::Heartbeat()),
          MakeCase(samples::BatchCommand(3)),
          MakeCase(samples::BatchObservation(2)),
          MakeCase(samples::Command(2, 4)),
          MakeCase(samples::Observation(1, 25)),
          MakeCase(samples::State()),
          MakeCase(samples::Training()),
          MakeCase(samples::Reply()),
          MakeCase(samples::Request("request-run", 2, 13, 4)),
          MakeCase(samples::RecordAck()),
          MakeCase(samples::Video()),
          MakeCase(samples::PolicySnapshot(3, 3, 2, 4))};
}

// Validates a copy of exactly `size` bytes, so that ASan flags any read past them.
LcmCheck ValidateCopy(const Case& c, const std::vector<uint8_t>& bytes, size_t size) {
  const std::vector<uint8_t> copy(bytes.begin(), bytes.begin() + static_cast<ptrdiff_t>(size));
  return c.validate(copy.data(), copy.size(), nullptr);
}

TEST(LcmValidateTest, EveryTypeIsCovered) {
  EXPECT_EQ(AllCases().size(), 15u);  // one per lcmtypes/*.lcm (lcmtypes_test pins the files)
}

TEST(LcmValidateTest, ValidMessagesPassAndDecodeExactly) {
  for (const Case& c : AllCases()) {
    const LcmCheck check = c.validate(c.bytes.data(), c.bytes.size(), nullptr);
    EXPECT_TRUE(check.ok()) << c.name << ": " << check.Describe();
    EXPECT_TRUE(c.decode(c.bytes.data(), c.bytes.size()).ok()) << c.name;
    bool known = false;
    EXPECT_TRUE(ValidateAnyLcm(c.bytes.data(), c.bytes.size(), &known).ok()) << c.name;
    EXPECT_TRUE(known);
    EXPECT_STREQ(LcmTypeNameOf(lcm_wire::PeekFingerprint(c.bytes.data(), c.bytes.size())),
                 c.name.c_str());
  }
}

TEST(LcmValidateTest, DefaultMessagesPass) {
  // Empty strings and zero counts everywhere: the smallest legitimate encodings.
  const std::vector<Case> cases = {
      MakeCase(episode_data_t{}),      MakeCase(episode_summary_t{}),
      MakeCase(evaluation_result_t{}), MakeCase(heartbeat_t{}),
      MakeCase(sim_batch_command_t{}), MakeCase(sim_batch_observation_t{}),
      MakeCase(sim_command_t{}),       MakeCase(sim_observation_t{}),
      MakeCase(sim_state_t{}),         MakeCase(training_stats_t{}),
      MakeCase(uncertainty_reply_t{}), MakeCase(uncertainty_request_t{}),
      MakeCase(record_ack_t{}),        MakeCase(video_t{}),
      MakeCase(policy_snapshot_t{})};
  for (const Case& c : cases) {
    EXPECT_TRUE(c.decode(c.bytes.data(), c.bytes.size()).ok()) << c.name;
  }
}

TEST(LcmValidateTest, LargestLegitimateMessagesPass) {
  // The real limits: 256 envs of 28-value states, 50-step episodes of 25-value observations,
  // 64-command batches, 64 observations of object tasks.
  const std::vector<Case> cases = {
      MakeCase(samples::Request("r", 256, 28, 4)), MakeCase(samples::EpisodeData(50, 25, 4)),
      MakeCase(samples::BatchCommand(64)), MakeCase(samples::BatchObservation(64)),
      // SAC on an object task with 3 x 256 networks: about 1.7 MB, over the default cap.
      MakeCase(samples::PolicySnapshot(25, 3, 4, 256))};
  for (const Case& c : cases) {
    const LcmCheck check = c.decode(c.bytes.data(), c.bytes.size());
    EXPECT_TRUE(check.ok()) << c.name << ": " << check.Describe();
  }
}

TEST(LcmValidateTest, TheHostileRequestsAreRejected) {
  const auto strings = samples::HostileRequestStringLength();
  ASSERT_EQ(strings.size(), 88u);
  LcmCheck check = ValidateLcm<uncertainty_request_t>(strings.data(), strings.size());
  EXPECT_FALSE(check.ok());
  EXPECT_STREQ(check.field, "uncertainty_request_t.run_id");
  EXPECT_EQ(check.value, INT32_MIN);
  EXPECT_EQ(check.offset, 16u);
  EXPECT_NE(check.Describe().find("string length"), std::string::npos) << check.Describe();

  const auto envs = samples::HostileRequestNumEnvs();
  ASSERT_EQ(envs.size(), 80u);
  uncertainty_request_t request;
  check = DecodeLcm(envs.data(), envs.size(), &request);
  EXPECT_FALSE(check.ok());
  EXPECT_STREQ(check.field, "uncertainty_request_t.num_envs");
  EXPECT_EQ(check.value, 1 << 28);
  EXPECT_EQ(check.limit, uncertainty_request_t::MAX_NUM_ENVS);
  EXPECT_TRUE(request.state.empty());  // untouched: the decoder never ran

  const auto states = samples::HostileEpisodeNumStates();
  check = ValidateLcm<episode_data_t>(states.data(), states.size());
  EXPECT_FALSE(check.ok());
  EXPECT_STREQ(check.field, "episode_data_t.num_states");
}

// A string with a NUL inside (found by tests/fuzz/lcm_messages_fuzz.cc): it would decode, and
// the decoded message would not encode again (lcm-gen's encoder stops at the first NUL).
TEST(LcmValidateTest, StringsWithANulInsideAreRejected) {
  video_t video = samples::Video();
  video.run_id = "run-0123";
  std::vector<uint8_t> bytes = testing::Encode(video);
  const auto at = std::search(bytes.begin(), bytes.end(), video.run_id.begin(), video.run_id.end());
  ASSERT_NE(at, bytes.end());
  ASSERT_TRUE(ValidateLcm<video_t>(bytes.data(), bytes.size()).ok());
  at[3] = 0;  // "run\00123"
  const LcmCheck check = ValidateLcm<video_t>(bytes.data(), bytes.size());
  EXPECT_FALSE(check.ok());
  EXPECT_STREQ(check.field, "video_t.run_id");
  EXPECT_EQ(check.value, 3);
  EXPECT_NE(check.Describe().find("NUL before its end"), std::string::npos) << check.Describe();
}

TEST(LcmValidateTest, EveryHostileLengthAndCountIsRejected) {
  int patched = 0;
  for (const Case& c : AllCases()) {
    Recorder recorder;
    ASSERT_TRUE(c.validate(c.bytes.data(), c.bytes.size(), &recorder).ok()) << c.name;
    ASSERT_FALSE(recorder.fields.empty()) << c.name;
    for (const Field& f : recorder.fields) {
      ASSERT_EQ(f.bytes, 4u) << c.name;  // every bdrl length and count is an int32
      const size_t left = c.bytes.size() - f.offset - 4;
      // Strings: negative, 0, past the end, and one short (the last byte is then not the
      // NUL). Counts: negative, 2^28, one over the maximum.
      std::vector<int64_t> values{INT32_MIN, -1, INT32_MAX};
      if (f.kind == lcm_wire::FieldKind::kStringLength) {
        int32_t length = 0;
        for (size_t i = 0; i < 4; ++i) length = (length << 8) | c.bytes[f.offset + i];
        values.push_back(0);
        values.push_back(static_cast<int64_t>(left) + 1);
        if (length > 1) values.push_back(length - 1);
      } else {
        values.push_back(1 << 28);
        values.push_back(f.max + 1);
      }
      for (const int64_t value : values) {
        std::vector<uint8_t> bytes = c.bytes;
        PutInt32(bytes, f.offset, static_cast<int32_t>(value));
        const LcmCheck check = ValidateCopy(c, bytes, bytes.size());
        EXPECT_FALSE(check.ok()) << c.name << " field at byte " << f.offset << " = " << value;
        EXPECT_FALSE(c.decode(bytes.data(), bytes.size()).ok());
        ++patched;
      }
    }
  }
  EXPECT_GT(patched, 100);
}

TEST(LcmValidateTest, EveryTruncationIsRejected) {
  for (const Case& c : AllCases()) {
    for (size_t size = 0; size < c.bytes.size(); ++size) {
      EXPECT_FALSE(ValidateCopy(c, c.bytes, size).ok()) << c.name << " cut to " << size;
    }
  }
}

TEST(LcmValidateTest, WrongFingerprintsAreRejected) {
  const std::vector<Case> cases = AllCases();
  for (const Case& c : cases) {
    for (size_t i = 0; i < 8; ++i) {
      std::vector<uint8_t> bytes = c.bytes;
      bytes[i] ^= 0x10;
      const LcmCheck check = c.validate(bytes.data(), bytes.size(), nullptr);
      EXPECT_FALSE(check.ok());
      EXPECT_NE(check.Describe().find("fingerprint"), std::string::npos) << check.Describe();
    }
    for (const Case& other : cases) {  // another type's valid message
      if (other.name == c.name) continue;
      EXPECT_FALSE(c.validate(other.bytes.data(), other.bytes.size(), nullptr).ok())
          << other.name << " as " << c.name;
    }
  }
  const std::vector<uint8_t> garbage(64, 0xAB);
  bool known = true;
  EXPECT_FALSE(ValidateAnyLcm(garbage.data(), garbage.size(), &known).ok());
  EXPECT_FALSE(known);
}

TEST(LcmValidateTest, TrailingBytesAreRejected) {
  // Policy: a message is exactly one encoding, as every bdrl publisher sends it.
  for (const Case& c : AllCases()) {
    std::vector<uint8_t> bytes = c.bytes;
    bytes.push_back(0);
    const LcmCheck check = c.validate(bytes.data(), bytes.size(), nullptr);
    EXPECT_FALSE(check.ok()) << c.name;
    EXPECT_NE(check.Describe().find("trailing"), std::string::npos) << check.Describe();
  }
}

TEST(LcmValidateTest, OversizedMessagesAreRejectedBeforeTheWalk) {
  heartbeat_t beat = samples::Heartbeat();
  beat.message.assign(kMaxLcmMessageBytes, 'x');  // well-formed, but over the cap
  const auto bytes = Encode(beat);
  const LcmCheck check = ValidateLcm<heartbeat_t>(bytes.data(), bytes.size());
  EXPECT_FALSE(check.ok());
  EXPECT_NE(check.Describe().find("cap"), std::string::npos) << check.Describe();
  beat.message.resize(1000);
  EXPECT_TRUE(ValidateLcm<heartbeat_t>(Encode(beat).data(), Encode(beat).size()).ok());
}

TEST(LcmValidateTest, CountsAtTheirMaximumPassAndOneMoreFails) {
  heartbeat_t beat{};
  beat.num_counters = heartbeat_t::MAX_NUM_COUNTERS;
  beat.counter_names.assign(static_cast<size_t>(beat.num_counters), "c");
  beat.counter_values.assign(static_cast<size_t>(beat.num_counters), 1);
  EXPECT_TRUE(ValidateLcm<heartbeat_t>(Encode(beat).data(), Encode(beat).size()).ok());
  ++beat.num_counters;
  beat.counter_names.emplace_back("c");
  beat.counter_values.push_back(1);
  const LcmCheck check = ValidateLcm<heartbeat_t>(Encode(beat).data(), Encode(beat).size());
  EXPECT_FALSE(check.ok());
  EXPECT_STREQ(check.field, "heartbeat_t.num_counters");
}

TEST(LcmValidateTest, NestedStructsAreValidatedToo) {
  // A hostile run_id length inside the second command of a batch.
  const sim_batch_command_t batch = samples::BatchCommand(3);
  auto bytes = Encode(batch);
  const size_t first = 8 + 8 + 4 + batch.run_id.size() + 1 + 4;
  const size_t second = first + static_cast<size_t>(batch.commands[0]._getEncodedSizeNoHash());
  PutInt32(bytes, second + 8, INT32_MIN);
  LcmCheck check = ValidateLcm<sim_batch_command_t>(bytes.data(), bytes.size());
  EXPECT_FALSE(check.ok());
  EXPECT_STREQ(check.field, "sim_command_t.run_id");
  EXPECT_EQ(check.offset, second + 8);
  // And an action_dim of 2^28 in the first.
  bytes = Encode(batch);
  // utime, run_id, then seq, env_id, command, seed, record, episode, grasped (31 bytes),
  // evaluation, eval_episode, algorithm, bayes.
  const size_t labels = 4 + 4 + 4 + batch.commands[0].algorithm.size() + 1 + 1;
  PutInt32(bytes, first + 8 + 4 + batch.run_id.size() + 1 + 31 + labels, 1 << 28);
  check = ValidateLcm<sim_batch_command_t>(bytes.data(), bytes.size());
  EXPECT_FALSE(check.ok());
  EXPECT_STREQ(check.field, "sim_command_t.action_dim");
}

// Random mutations of valid messages: validate, and decode what passed. Never a crash, a
// sanitizer report or an allocation from an unchecked count; whatever passes decodes to
// exactly its bytes.
TEST(LcmValidateTest, RandomMutationsNeverCrashValidateThenDecode) {
  const std::vector<Case> cases = AllCases();
  std::mt19937_64 rng(20240611);
  const int32_t interesting[] = {0,  1,  -1, 2,   INT32_MIN, INT32_MAX, 1 << 28,
                                 63, 64, 65, 256, 1025,      -2,        0x7FFF};
  int passed = 0, rejected = 0;
  for (int iteration = 0; iteration < 20000; ++iteration) {
    const Case& c = cases[rng() % cases.size()];
    std::vector<uint8_t> bytes = c.bytes;
    const int mutations = 1 + static_cast<int>(rng() % 3);
    for (int m = 0; m < mutations && !bytes.empty(); ++m) {
      const size_t at = rng() % bytes.size();
      switch (rng() % 6) {
        case 0:
          bytes[at] ^= static_cast<uint8_t>(1u << (rng() % 8));
          break;
        case 1:
          bytes[at] = static_cast<uint8_t>(rng());
          break;
        case 2:
          if (at + 4 <= bytes.size()) {
            PutInt32(bytes, at, interesting[rng() % (sizeof(interesting) / sizeof(int32_t))]);
          }
          break;
        case 3:
          bytes.resize(at);
          break;
        case 4:
          bytes.insert(bytes.begin() + static_cast<ptrdiff_t>(at), static_cast<uint8_t>(rng()));
          break;
        default:
          bytes.erase(bytes.begin() + static_cast<ptrdiff_t>(at));
          break;
      }
    }
    // Exactly sized copies, so that ASan sees any read past the end.
    const std::vector<uint8_t> copy = bytes;
    const LcmCheck check = c.decode(copy.data(), copy.size());
    bool known = false;
    const LcmCheck any = ValidateAnyLcm(copy.data(), copy.size(), &known);
    EXPECT_EQ(check.ok() && known, any.ok());
    if (check.ok()) {
      ++passed;
      EXPECT_EQ(c.raw_decode(copy.data(), copy.size()), static_cast<int>(copy.size()));
    } else {
      ++rejected;
    }
  }
  // Both outcomes are exercised (value bytes mutate into valid messages).
  EXPECT_GT(passed, 1000);
  EXPECT_GT(rejected, 5000);
}

// The same bytes straight into lcm-gen's decoder: the bugs the validators stop. The string
// case dies reading past the buffer (SIGSEGV, or ASan's report); the count cases are given a
// memory limit, so that the gigabyte allocation fails at once (bad_alloc, turned into an
// abort here) instead of stalling the machine. Not under ASan, which reserves terabytes of
// address space and cannot run under RLIMIT_AS.
// GCC defines __SANITIZE_ADDRESS__; clang answers __has_feature(address_sanitizer).
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BDRL_TEST_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(BDRL_TEST_ASAN)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif

void LimitMemory(size_t bytes) {
  if (kAsan) return;
  const rlimit limit{bytes, bytes};
  setrlimit(RLIMIT_AS, &limit);
}

[[noreturn]] void DieOf(const std::exception& e) {
  std::fprintf(stderr, "decoder threw %s\n", e.what());
  std::abort();
}

TEST(LcmValidateDeathTest, GeneratedDecoderAloneDiesOnTheStringLength) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const auto bytes = samples::HostileRequestStringLength();
  EXPECT_DEATH(
      {
        LimitMemory(size_t{4} << 30);  // room for the 2 GiB string, not for more
        try {
          const std::vector<uint8_t> copy = bytes;
          uncertainty_request_t request;
          request.decode(copy.data(), 0, static_cast<int>(copy.size()));
          std::fprintf(stderr, "survived: run_id of %zu bytes\n", request.run_id.size());
        } catch (const std::exception& e) {
          DieOf(e);
        }
      },
      "");
}

TEST(LcmValidateDeathTest, GeneratedDecoderAloneAllocatesFromTheCount) {
  if (kAsan) GTEST_SKIP() << "gigabyte allocations under ASan would take the machine's memory";
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const auto request_bytes = samples::HostileRequestNumEnvs();
  EXPECT_DEATH(
      {
        LimitMemory(size_t{1} << 30);
        try {
          uncertainty_request_t request;
          request.decode(request_bytes.data(), 0, static_cast<int>(request_bytes.size()));
        } catch (const std::exception& e) {
          DieOf(e);
        }
      },
      "decoder threw std::bad_alloc");
  const auto episode_bytes = samples::HostileEpisodeNumStates();
  EXPECT_DEATH(
      {
        LimitMemory(size_t{1} << 30);
        try {
          episode_data_t episode;
          episode.decode(episode_bytes.data(), 0, static_cast<int>(episode_bytes.size()));
        } catch (const std::exception& e) {
          DieOf(e);
        }
      },
      "decoder threw std::bad_alloc");
}

}  // namespace
}  // namespace bdrl
