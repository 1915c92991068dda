// Message tags: HMAC-SHA256 against RFC 4231's vectors, one reused context giving the same tag
// every time, every flipped byte and every wrong trailer length rejected, the layout validator
// accepting exactly one trailer, key files of mode 0600, and a keyed LcmBus dropping and
// counting untagged and wrongly tagged messages (memq://: a bus hears its own messages).
#include "common/message_tag.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bdrl/heartbeat_t.hpp"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"

namespace bdrl {
namespace {

std::string Hex(const uint8_t* bytes, size_t size) {
  std::string out;
  char digit[3];
  for (size_t i = 0; i < size; ++i) {
    std::snprintf(digit, sizeof(digit), "%02x", bytes[i]);
    out += digit;
  }
  return out;
}

std::vector<uint8_t> Bytes(const std::string& s) { return {s.begin(), s.end()}; }

std::vector<uint8_t> Key(uint8_t fill) { return std::vector<uint8_t>(kRunKeyBytes, fill); }

std::vector<uint8_t> EncodedBeat() {
  heartbeat_t beat;
  beat.run_id = "run";
  beat.service = "bdrl-sim";
  beat.instance = "envs 0-0";
  beat.pid = 1234;
  beat.seq = 7;
  beat.message = "ok";
  beat.num_counters = 1;
  beat.counter_names = {"steps"};
  beat.counter_values = {99};
  std::vector<uint8_t> bytes(static_cast<size_t>(beat.getEncodedSize()));
  beat.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

// The message as a keyed bus sends it: payload, magic, tag.
std::vector<uint8_t> Tagged(MessageTagger& tagger, const std::string& channel,
                            std::vector<uint8_t> payload) {
  const size_t size = payload.size();
  payload.resize(size + lcm_wire::kTagTrailerBytes);
  tagger.AppendTrailer(channel, payload.data(), size);
  return payload;
}

TEST(MessageTagTest, Rfc4231TestCasesOneAndTwo) {
  MessageTagger case1(std::vector<uint8_t>(20, 0x0b));
  uint8_t out[lcm_wire::kTagBytes];
  const auto hi = Bytes("Hi There");
  case1.Hmac(hi.data(), hi.size(), out);
  EXPECT_EQ(Hex(out, sizeof(out)),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
  // The context is reused: the same input gives the same tag again.
  case1.Hmac(hi.data(), hi.size(), out);
  EXPECT_EQ(Hex(out, sizeof(out)),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
  MessageTagger case2(Bytes("Jefe"));
  const auto what = Bytes("what do ya want for nothing?");
  case2.Hmac(what.data(), what.size(), out);
  EXPECT_EQ(Hex(out, sizeof(out)),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
}

TEST(MessageTagTest, TagIsTheHmacOfChannelNulAndPayload) {
  MessageTagger tagger(Key(7));
  const auto payload = EncodedBeat();
  uint8_t tag[lcm_wire::kTagBytes], expected[lcm_wire::kTagBytes];
  tagger.Tag("HEARTBEAT", payload.data(), payload.size(), tag);
  std::vector<uint8_t> input = Bytes("HEARTBEAT");
  input.push_back(0);
  input.insert(input.end(), payload.begin(), payload.end());
  tagger.Hmac(input.data(), input.size(), expected);
  EXPECT_EQ(Hex(tag, sizeof(tag)), Hex(expected, sizeof(expected)));
}

TEST(MessageTagTest, EveryFlippedByteAndAnotherChannelOrKeyIsRejected) {
  MessageTagger tagger(Key(7));
  const auto message = Tagged(tagger, "HEARTBEAT", EncodedBeat());
  EXPECT_EQ(tagger.Verify("HEARTBEAT", message.data(), message.size()),
            MessageTagger::Verdict::kOk);
  for (size_t i = 0; i < message.size(); ++i) {
    auto flipped = message;
    flipped[i] ^= 0x01;
    EXPECT_NE(tagger.Verify("HEARTBEAT", flipped.data(), flipped.size()),
              MessageTagger::Verdict::kOk)
        << "byte " << i;
  }
  EXPECT_EQ(tagger.Verify("HEARTBEAT2", message.data(), message.size()),
            MessageTagger::Verdict::kWrongTag);
  MessageTagger other(Key(8));
  EXPECT_EQ(other.Verify("HEARTBEAT", message.data(), message.size()),
            MessageTagger::Verdict::kWrongTag);
}

TEST(MessageTagTest, TrailersOfTheWrongLengthAreRejected) {
  MessageTagger tagger(Key(7));
  const auto payload = EncodedBeat();
  const auto message = Tagged(tagger, "HEARTBEAT", payload);
  EXPECT_EQ(tagger.Verify("HEARTBEAT", payload.data(), payload.size()),
            MessageTagger::Verdict::kUntagged);
  auto shorter = message;
  shorter.pop_back();  // a 31-byte tag
  EXPECT_NE(tagger.Verify("HEARTBEAT", shorter.data(), shorter.size()),
            MessageTagger::Verdict::kOk);
  auto longer = message;
  longer.push_back(0);
  EXPECT_NE(tagger.Verify("HEARTBEAT", longer.data(), longer.size()), MessageTagger::Verdict::kOk);
  EXPECT_EQ(tagger.Verify("HEARTBEAT", message.data(), 10), MessageTagger::Verdict::kUntagged);
}

// What lcm-logger records and the project's readers decode: a tagged message validates and
// decodes to the payload, with or without the key; any other trailer fails.
TEST(MessageTagTest, TheValidatorAcceptsExactlyOneTagTrailer) {
  MessageTagger tagger(Key(7));
  const auto payload = EncodedBeat();
  const auto message = Tagged(tagger, "HEARTBEAT", payload);
  heartbeat_t beat;
  const LcmCheck check = DecodeLcm(message.data(), message.size(), &beat);
  ASSERT_TRUE(check.ok()) << check.Describe();
  EXPECT_EQ(check.payload, payload.size());
  EXPECT_EQ(beat.counter_values.at(0), 99);
  EXPECT_TRUE(ValidateLcm<heartbeat_t>(payload.data(), payload.size()).ok());
  auto shorter = message;
  shorter.pop_back();
  EXPECT_FALSE(ValidateLcm<heartbeat_t>(shorter.data(), shorter.size()).ok());
  auto longer = message;
  longer.push_back(0);
  EXPECT_FALSE(ValidateLcm<heartbeat_t>(longer.data(), longer.size()).ok());
  auto wrong_magic = message;
  wrong_magic[payload.size()] = 'X';
  const LcmCheck wrong = ValidateLcm<heartbeat_t>(wrong_magic.data(), wrong_magic.size());
  EXPECT_FALSE(wrong.ok());
  EXPECT_NE(wrong.Describe().find("trailing"), std::string::npos) << wrong.Describe();
  // Two trailers are not one.
  auto twice = message;
  twice.insert(twice.end(), message.end() - lcm_wire::kTagTrailerBytes, message.end());
  EXPECT_FALSE(ValidateLcm<heartbeat_t>(twice.data(), twice.size()).ok());
}

class KeyFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/message_tag_test";
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  std::string dir_;
};

TEST_F(KeyFileTest, CreatedKeysAreRandomMode0600AndReadBack) {
  const std::string a = dir_ + "/a.key", b = dir_ + "/b.key";
  CreateKeyFile(a);
  CreateKeyFile(b);
  struct stat st {};
  ASSERT_EQ(stat(a.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(st.st_size, static_cast<off_t>(kRunKeyBytes));
  const auto key_a = ReadKeyFile(a);
  EXPECT_EQ(key_a.size(), kRunKeyBytes);
  EXPECT_NE(key_a, ReadKeyFile(b));
  CreateKeyFile(a);  // replaced, still 0600
  EXPECT_NE(ReadKeyFile(a), key_a);
}

TEST_F(KeyFileTest, OpenModesAndWrongSizesAreRefused) {
  const std::string path = dir_ + "/k.key";
  CreateKeyFile(path);
  chmod(path.c_str(), 0644);
  EXPECT_THROW(ReadKeyFile(path), std::runtime_error);
  chmod(path.c_str(), 0600);
  std::ofstream(path, std::ios::app) << "x";
  EXPECT_THROW(ReadKeyFile(path), std::runtime_error);
  EXPECT_THROW(ReadKeyFile(dir_ + "/missing.key"), std::runtime_error);
}

// memq:// delivers a bus its own messages at the next Handle, and a message is checked when it
// is dispatched: one queued before UseKey arrives untagged, one queued under another key arrives
// with a wrong tag.
TEST(KeyedLcmBusTest, DropsAndCountsUntaggedAndWronglyTaggedMessages) {
  LcmBus bus("memq://");
  int received = 0;
  bus.Subscribe<heartbeat_t>(kHeartbeatChannel,
                             [&](const std::string&, const heartbeat_t&) { ++received; });
  const auto payload = EncodedBeat();
  bus.PublishRaw(kHeartbeatChannel, payload.data(), static_cast<int>(payload.size()));
  bus.UseKey(Key(1));
  EXPECT_TRUE(bus.tagged());
  bus.Handle(100);
  EXPECT_EQ(received, 0);
  EXPECT_EQ(bus.bad_tag(), 1);
  bus.PublishRaw(kHeartbeatChannel, payload.data(), static_cast<int>(payload.size()));
  bus.UseKey(Key(2));
  bus.Handle(100);
  EXPECT_EQ(received, 0);
  EXPECT_EQ(bus.bad_tag(), 2);
  heartbeat_t beat;
  DecodeLcm(payload.data(), payload.size(), &beat);
  bus.Publish(kHeartbeatChannel, beat);  // tagged with key 2
  bus.Handle(100);
  EXPECT_EQ(received, 1);
  EXPECT_EQ(bus.bad_tag(), 2);
  EXPECT_EQ(bus.rejected(), 0);
}

// A keyed service's heartbeat carries the bus's drops as bad_tag; an unkeyed one has none.
TEST(KeyedLcmBusTest, LcmsOwnSelfTestIsDroppedUncounted) {
  LcmBus bus("memq://");
  std::vector<std::string> channels;
  bus.SubscribeRaw(".*", [&](const std::string& c, const void*, int) { channels.push_back(c); });
  const std::string probe = "self test";
  bus.PublishRaw(lcm_wire::kSelfTestChannel, probe.data(),
                 static_cast<int>(probe.size()));  // untagged
  bus.UseKey(Key(4));
  bus.PublishRaw("OTHER", probe.data(), static_cast<int>(probe.size()));  // tagged by the bus
  bus.Handle(100);
  bus.Handle(100);
  EXPECT_EQ(channels, std::vector<std::string>{"OTHER"});
  EXPECT_EQ(bus.bad_tag(), 0);
}

TEST(KeyedLcmBusTest, HeartbeatCarriesBadTag) {
  LcmBus bus("memq://");
  std::vector<heartbeat_t> beats;
  bus.Subscribe<heartbeat_t>(kHeartbeatChannel,
                             [&](const std::string&, const heartbeat_t& b) { beats.push_back(b); });
  CounterSet counters;
  counters.Register("steps");
  Heartbeat heartbeat("bdrl-sim", "x", "run");
  heartbeat.Tick(bus, 0.0, counters, 0.0);
  bus.Handle(100);
  ASSERT_EQ(beats.size(), 1u);
  EXPECT_EQ(beats[0].counter_names, std::vector<std::string>{"steps"});
  const auto payload = EncodedBeat();
  bus.PublishRaw(kHeartbeatChannel, payload.data(), static_cast<int>(payload.size()));
  bus.UseKey(Key(3));
  bus.Handle(100);  // the untagged one: dropped
  heartbeat.SetState(heartbeat_t::STATE_OK, "ok");
  heartbeat.Tick(bus, 1.0, counters, 0.0);
  bus.Handle(100);
  ASSERT_EQ(beats.size(), 2u);
  EXPECT_EQ(beats[1].counter_names, (std::vector<std::string>{"steps", "bad_tag"}));
  EXPECT_EQ(beats[1].counter_values.back(), 1);
}

}  // namespace
}  // namespace bdrl
