// bdrl-bench-render: off-screen rendering and encoding rate at 480x480 (FetchPush).
//   BM_RenderFrame   one frame rendered (OSMesa, with overlay) and encoded (libx264, 1 thread)
//                    into an MP4, as bdrl-render does it (items = frames)
//   BM_RenderOnly    the rendering alone, no encoding (items = frames)
// Wall-clock rates (UseRealTime): llvmpipe rasterises on its own threads, whose CPU time the
// main thread does not see. Their number follows LP_NUM_THREADS (bdrl-render sets 1).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <string>
#include <vector>

#include "render_service/episode_renderer.h"
#include "render_service/video_writer.h"
#include "sim_service/fetch_env.h"

namespace {

using bdrl::sim::EpisodeRenderer;
using bdrl::sim::FetchEnv;
using bdrl::sim::TaskId;

// The states of one seeded episode with a fixed sweeping action, cycled through by the loops.
struct Episode {
  std::vector<std::vector<double>> qpos;
  std::vector<std::array<double, 3>> goal;
};

Episode RecordEpisode() {
  FetchEnv env(TaskId::kPush);
  env.Reset(3);
  Episode e;
  for (int t = 0; t <= bdrl::sim::kMaxEpisodeSteps; ++t) {
    e.qpos.emplace_back(static_cast<size_t>(env.nq()));
    env.GetQpos(e.qpos.back().data());
    e.goal.push_back(env.desired_goal());
    const double action[bdrl::sim::kActionDim] = {0.5, t < 25 ? 0.8 : -0.8, -0.2, 0.0};
    if (t < bdrl::sim::kMaxEpisodeSteps) env.Step(action);
  }
  return e;
}

void RenderLoop(benchmark::State& state, bool encode) {
  const Episode episode = RecordEpisode();
  EpisodeRenderer renderer(TaskId::kPush);
  const std::string path = "/tmp/bdrl_bench_render_" + std::to_string(getpid()) + ".mp4";
  bdrl::sim::VideoWriter writer(path);
  std::vector<uint8_t> rgb(3 * 480 * 480);
  bdrl::sim::OverlayText text;
  size_t i = 0;
  for (auto _ : state) {
    text.step = static_cast<int>(i);
    renderer.RenderFrame(episode.qpos[i].data(), episode.goal[i].data(), &text, rgb.data());
    if (encode) writer.WriteFrame(rgb.data());
    i = (i + 1) % episode.qpos.size();
  }
  writer.Close();  // untimed: the frames still in x264's lookahead (about 10) are a small share
  std::remove(path.c_str());
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}

void BM_RenderFrame(benchmark::State& state) { RenderLoop(state, true); }
void BM_RenderOnly(benchmark::State& state) { RenderLoop(state, false); }

BENCHMARK(BM_RenderFrame)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_RenderOnly)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
