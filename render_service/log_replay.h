// Videos made again from a run's LCM log. bdrl-logger keeps every SIM_STATE message of a run in
// <run>/log.lcmlog.NN, so the recorded episodes that a killed or overloaded bdrl-render never
// finished can be rendered afterwards: the log's recorded episodes, in order, minus those that
// already have a row in videos/index.csv, go to a RenderWorker. No LCM: the log is read as
// bytes (logger/event_log.h), each message's tag is checked with the run's key when there is
// one, and each is validated before it is decoded (DecodeLcm), as on the wire.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "render_service/render_worker.h"

namespace bdrl::sim {

struct LogReplayStats {
  int64_t episodes = 0;         // whole recorded episodes of the run in the log
  int64_t already_indexed = 0;  // of those, the ones with a row in videos/index.csv
  int64_t submitted = 0;        // handed to the worker to render
  int64_t incomplete = 0;       // episodes whose states are not all in the log
  int64_t bad_tag = 0;          // SIM_STATE messages that fail the run's tag
  int64_t rejected = 0;         // SIM_STATE messages that fail validation
  int64_t foreign_run = 0;      // SIM_STATE messages of another run
};

// Submits to `worker` the recorded episodes of run `run_id` in the logs under `run_dir`
// (log.lcmlog.00, .01, ...) that videos/index.csv (under worker's out_dir/<run_id>) does not
// index yet. An identity (VideoIdentity) that occurs k times in the log and has n rows is
// rendered for its occurrences after the first n. `key` empty: messages are not checked for a
// tag. A video file of a missing episode left half-written by a killed renderer is replaced.
// The caller starts the worker and Finish()es it. Throws std::runtime_error when there is no
// log.
LogReplayStats SubmitMissingVideos(const std::filesystem::path& run_dir, const std::string& run_id,
                                   const std::vector<uint8_t>& key, RenderWorker& worker,
                                   const std::filesystem::path& out_dir);

}  // namespace bdrl::sim
