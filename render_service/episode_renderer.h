// EpisodeRenderer: off-screen frames of a Fetch task from recorded states (qpos + goal), with
// OSMesa (software GL) and MuJoCo's mjr_* renderer, and whole episodes encoded to MP4. No LCM.
//
// Camera: the Gymnasium Fetch viewer's free camera (distance 2.5, azimuth 132, elevation -14,
// lookat (1.3, 0.75, 0.55)); Slide looks 0.3 m further along its long table (DefaultCamera).
// The goal marker is the model's target0 site, moved onto the goal (FetchEnv::SetRenderState).
// Overlay (two boxes at the top): run (training, or which evaluation and its episode),
// episode, step, return so far, success and the executed action's source (policy or Bayesian)
// on the left; algorithm, Bayes on/off, U_model, U_aleatoric, U_reward on the right.
//
// GL set-up: Debian's libmujoco.so does not link libGL; its glad loader looks up
// eglGetProcAddress, then OSMesaGetProcAddress, then glXGetProcAddressARB in the process's
// global symbols (dlopen(NULL)). This library links libOSMesa, so the OSMesa one is found; a
// process that also loads libEGL would get EGL's functions, so the constructor refuses that.
// One renderer belongs to one thread at a time; several may share a thread (each makes its
// own OSMesa context current before drawing).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "render_service/video_writer.h"
#include "sim_service/fetch_env.h"

namespace bdrl::sim {

// A free camera: metres and degrees, as in mjvCamera.
struct CameraPose {
  double distance = 2.5;
  double azimuth = 132.0;
  double elevation = -14.0;
  std::array<double, 3> lookat{1.3, 0.75, 0.55};
};

// The viewer camera of `task` (Slide's lookat x is 1.6 instead of 1.3, to show its far goals).
CameraPose DefaultCamera(TaskId task);

struct RenderOptions {
  int width = 480;                   // pixels (even, for yuv420p)
  int height = 480;                  // pixels (even)
  bool overlay = true;               // draw the text overlay in RenderEpisode
  std::optional<CameraPose> camera;  // DefaultCamera(task) when empty
};

// One recorded state of an episode (sim_state_t's content) plus optional uncertainties.
struct EpisodeFrame {
  std::vector<double> qpos;              // nq values, MuJoCo order
  std::array<double, 3> desired_goal{};  // metres, world
  int step = 0;                          // 0 after reset, then 1..50
  double reward = 0.0;                   // reward of the step that led here
  bool success = false;                  // success after this step
  std::array<double, 3> uncertainty{};   // U_model, U_aleatoric, U_reward; 0 when unknown
  int8_t source = 0;                     // of the action that led here: 0 policy, 1 Bayesian
};

// What an episode's overlay says about the whole episode.
struct EpisodeLabel {
  int64_t episode = 0;
  int32_t evaluation = 0;    // 0: training; k >= 1: the run's k-th evaluation
  int32_t eval_episode = 0;  // episode within the evaluation
  std::string algorithm;     // empty: not shown
  bool bayes = false;
};

// What the overlay shows on one frame.
struct OverlayText {
  EpisodeLabel label;
  int step = 0;
  double return_so_far = 0.0;
  bool success = false;
  std::array<double, 3> uncertainty{};  // U_model, U_aleatoric, U_reward
  int8_t source = 0;                    // 0 policy, 1 Bayesian (not shown at step 0)
};

// Summary of a written episode video.
struct EpisodeVideo {
  int num_frames = 0;
  bool success = false;         // final frame's success
  double episode_return = 0.0;  // sum of rewards
  std::string codec;            // encoder used, e.g. "libx264"
};

class EpisodeRenderer {
 public:
  // Loads the task model, creates the OSMesa context and MuJoCo's GL resources.
  // @throws std::runtime_error when the model does not load or GL cannot be set up.
  explicit EpisodeRenderer(TaskId task, const RenderOptions& options = {},
                           const std::string& model_dir = DefaultModelDir());
  ~EpisodeRenderer();
  EpisodeRenderer(const EpisodeRenderer&) = delete;
  EpisodeRenderer& operator=(const EpisodeRenderer&) = delete;

  // Draws the state into rgb (width * height * 3 bytes, RGB24, top row first); overlay may be
  // nullptr. @throws std::invalid_argument on a non-finite qpos or goal.
  void RenderFrame(const double* qpos, const double* desired_goal, const OverlayText* overlay,
                   uint8_t* rgb);

  // Renders every frame, in order, into an MP4 at `path` (written as <path>.part, then renamed).
  // @throws std::invalid_argument when a frame's qpos does not have nq values or there are no
  // frames; std::runtime_error from the encoder.
  EpisodeVideo RenderEpisode(const EpisodeLabel& label, const std::vector<EpisodeFrame>& frames,
                             const std::string& path, const VideoOptions& video = {});
  // A training episode without algorithm label.
  EpisodeVideo RenderEpisode(int64_t episode, const std::vector<EpisodeFrame>& frames,
                             const std::string& path, const VideoOptions& video = {});

  TaskId task() const;
  int nq() const;
  int width() const;
  int height() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bdrl::sim
