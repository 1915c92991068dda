// The bdrl message types, indexed so that a fuzz input's selector byte picks one.
#pragma once

#include <cstdint>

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

namespace bdrl::fuzz {

template <typename T>
struct TypeTag {
  using type = T;
};

inline constexpr int kMessageTypes = 15;

// Calls f(TypeTag<T>{}) for type number index % kMessageTypes.
template <typename F>
void ForMessageType(uint8_t index, F&& f) {
  switch (index % kMessageTypes) {
    case 0:
      f(TypeTag<episode_data_t>{});
      break;
    case 1:
      f(TypeTag<episode_summary_t>{});
      break;
    case 2:
      f(TypeTag<evaluation_result_t>{});
      break;
    case 3:
      f(TypeTag<heartbeat_t>{});
      break;
    case 4:
      f(TypeTag<policy_snapshot_t>{});
      break;
    case 5:
      f(TypeTag<record_ack_t>{});
      break;
    case 6:
      f(TypeTag<sim_batch_command_t>{});
      break;
    case 7:
      f(TypeTag<sim_batch_observation_t>{});
      break;
    case 8:
      f(TypeTag<sim_command_t>{});
      break;
    case 9:
      f(TypeTag<sim_observation_t>{});
      break;
    case 10:
      f(TypeTag<sim_state_t>{});
      break;
    case 11:
      f(TypeTag<training_stats_t>{});
      break;
    case 12:
      f(TypeTag<uncertainty_reply_t>{});
      break;
    case 13:
      f(TypeTag<uncertainty_request_t>{});
      break;
    default:
      f(TypeTag<video_t>{});
      break;
  }
}

}  // namespace bdrl::fuzz
