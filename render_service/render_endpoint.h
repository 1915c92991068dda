// RenderEndpoint: bdrl-render's LCM side. Groups SIM_STATE messages into whole episodes
// (EpisodeCollector) on the LCM thread and hands each finished one to the RenderWorker;
// publishes the worker's finished videos on RENDER_VIDEO (video_t). Undecodable states, states
// that fail validation and broken episodes are counted on the worker (decode_error, bad_state,
// incomplete_episodes).
#pragma once

#include <string>

#include "bdrl/sim_state_t.hpp"
#include "common/counters.h"
#include "common/lcm_bus.h"
#include "render_service/episode_collector.h"
#include "render_service/render_worker.h"

namespace bdrl::sim {

inline constexpr const char* kRenderVideoChannel = "RENDER_VIDEO";

class RenderEndpoint {
 public:
  // Subscribes on `bus`; both must outlive the endpoint. run_id: render only that run's states
  // ("" = any run); another run's are counted as foreign_run, so two runs on one LCM URL never
  // write each other's videos.
  RenderEndpoint(RenderWorker& worker, LcmBus& bus, std::string run_id = "");
  ~RenderEndpoint();
  RenderEndpoint(const RenderEndpoint&) = delete;
  RenderEndpoint& operator=(const RenderEndpoint&) = delete;

  // Publishes the videos finished since the last call; *counters gets the worker's counters.
  void PublishVideos(CounterSet* counters);

 private:
  void OnState(const sim_state_t& state);

  RenderWorker& worker_;
  LcmBus& bus_;
  std::string run_id_;
  EpisodeCollector collector_;
  int subscription_ = -1;
};

}  // namespace bdrl::sim
