#include "render_service/render_endpoint.h"

#include <cstdint>
#include <optional>
#include <utility>

#include "bdrl/video_t.hpp"
#include "sim_service/sim_protocol.h"

namespace bdrl::sim {

RenderEndpoint::RenderEndpoint(RenderWorker& worker, LcmBus& bus, std::string run_id)
    : worker_(worker), bus_(bus), run_id_(std::move(run_id)) {
  // A deep subscriber queue: a recorded episode arrives as a burst of 51 states.
  subscription_ = bus_.Subscribe<sim_state_t>(
      kSimStateChannel, [this](const std::string&, const sim_state_t& state) { OnState(state); },
      [this](const std::string&, const std::string&) { worker_.Count("decode_error"); }, 200);
}

RenderEndpoint::~RenderEndpoint() { bus_.Unsubscribe(subscription_); }

void RenderEndpoint::OnState(const sim_state_t& state) {
  if (!run_id_.empty() && state.run_id != run_id_) {
    worker_.Count("foreign_run");
    return;
  }
  const int64_t incomplete = collector_.incomplete_episodes();
  const int64_t bad = collector_.bad_states();
  std::optional<RecordedEpisode> done = collector_.Add(state);
  if (collector_.incomplete_episodes() != incomplete) {
    worker_.Count("incomplete_episodes", collector_.incomplete_episodes() - incomplete);
  }
  if (collector_.bad_states() != bad) worker_.Count("bad_state");
  if (done) worker_.Submit(std::move(*done));
}

void RenderEndpoint::PublishVideos(CounterSet* counters) {
  for (const video_t& video : worker_.TakeVideos(counters)) {
    bus_.Publish(kRenderVideoChannel, video);
  }
}

}  // namespace bdrl::sim
