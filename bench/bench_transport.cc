// bdrl-bench-transport: the cost of message tags (HMAC-SHA256, one reused context).
//   BM_Tag/<bytes>      tag a payload of that size, trailer written in place (items = messages)
//   BM_Verify/<bytes>   verify a tagged message of that payload size (items = messages)
//   BM_PublishHandle/<bytes>/<tagged> one publish and its delivery through LcmBus on memq://
//                       (no network), untagged (0) or tagged and verified (1): the tag's share
//                       of what a message costs in the process that sends or receives it.
// Sizes: 128 B (a sim command), 1 KiB (an observation batch of a few envs), 64 KiB (the largest
// bdrl messages, docs/messages.md).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "common/lcm_bus.h"
#include "common/message_tag.h"

namespace {

const std::vector<uint8_t> kKey(bdrl::kRunKeyBytes, 0x42);

void BM_Tag(benchmark::State& state) {
  const auto size = static_cast<size_t>(state.range(0));
  bdrl::MessageTagger tagger(kKey);
  std::vector<uint8_t> message(size + bdrl::lcm_wire::kTagTrailerBytes, 0x17);
  for (auto _ : state) {
    tagger.AppendTrailer("SIM_OBSERVATION_BATCH", message.data(), size);
    benchmark::DoNotOptimize(message.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(size));
}
BENCHMARK(BM_Tag)->Arg(128)->Arg(1024)->Arg(65536);

void BM_Verify(benchmark::State& state) {
  const auto size = static_cast<size_t>(state.range(0));
  bdrl::MessageTagger tagger(kKey);
  std::vector<uint8_t> message(size + bdrl::lcm_wire::kTagTrailerBytes, 0x17);
  tagger.AppendTrailer("SIM_OBSERVATION_BATCH", message.data(), size);
  for (auto _ : state) {
    const auto verdict = tagger.Verify("SIM_OBSERVATION_BATCH", message.data(), message.size());
    if (verdict != bdrl::MessageTagger::Verdict::kOk) state.SkipWithError("tag rejected");
    benchmark::DoNotOptimize(verdict);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(size));
}
BENCHMARK(BM_Verify)->Arg(128)->Arg(1024)->Arg(65536);

void BM_PublishHandle(benchmark::State& state) {
  const auto size = static_cast<int>(state.range(0));
  bdrl::LcmBus bus("memq://");
  if (state.range(1) != 0) bus.UseKey(kKey);
  int64_t received = 0;
  bus.SubscribeRaw("BENCH", [&](const std::string&, const void*, int) { ++received; });
  const std::vector<uint8_t> payload(static_cast<size_t>(size), 0x17);
  for (auto _ : state) {
    bus.PublishRaw("BENCH", payload.data(), size);
    bus.Handle(0);
  }
  if (received != static_cast<int64_t>(state.iterations())) state.SkipWithError("lost messages");
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PublishHandle)->ArgsProduct({{128, 1024, 65536}, {0, 1}});

}  // namespace

BENCHMARK_MAIN();
