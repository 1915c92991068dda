#include "render_service/episode_renderer.h"

#include <GL/osmesa.h>
#include <dlfcn.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace bdrl::sim {
namespace {

constexpr int kMaxSceneGeoms = 2000;

bool AllFinite(const double* values, int n) {
  return std::all_of(values, values + n, [](double v) { return std::isfinite(v); });
}

// MuJoCo's glad takes the first of eglGetProcAddress / OSMesaGetProcAddress it finds.
void CheckGlLoaderWillPickOsMesa() {
  if (dlsym(RTLD_DEFAULT, "eglGetProcAddress") != nullptr) {
    throw std::runtime_error(
        "EpisodeRenderer: libEGL is loaded in this process, so MuJoCo would load EGL's GL "
        "functions instead of OSMesa's; keep libEGL out of the renderer's process");
  }
  if (dlsym(RTLD_DEFAULT, "OSMesaGetProcAddress") == nullptr) {
    throw std::runtime_error("EpisodeRenderer: OSMesaGetProcAddress is not a global symbol");
  }
}

}  // namespace

CameraPose DefaultCamera(TaskId task) {
  CameraPose pose;
  if (task == TaskId::kSlide) pose.lookat[0] = 1.6;
  return pose;
}

// ---------------------------------------------------------------------------------------------
// GL state
// ---------------------------------------------------------------------------------------------

struct EpisodeRenderer::Impl {
  Impl(TaskId task, const RenderOptions& opts, const std::string& model_dir)
      : env(task, model_dir), options(opts) {}

  void MakeCurrent() {
    if (!OSMesaMakeCurrent(gl, window.data(), GL_UNSIGNED_BYTE, options.width, options.height)) {
      throw std::runtime_error("EpisodeRenderer: OSMesaMakeCurrent failed");
    }
  }

  // The mocap body is not part of qpos; draw its marker at the gripper, where the weld holds it.
  void PlaceMocapMarker() {
    if (mocap_body < 0 || grip_site < 0) return;
    const mjModel* m = env.model();
    const double* grip = env.data()->site_xpos + 3 * grip_site;
    for (int i = 0; i < scene.ngeom; ++i) {
      mjvGeom& g = scene.geoms[i];
      if (g.objtype == mjOBJ_GEOM && m->geom_bodyid[g.objid] == mocap_body) {
        for (int k = 0; k < 3; ++k) g.pos[k] = static_cast<float>(grip[k]);
      }
    }
  }

  FetchEnv env;
  RenderOptions options;
  CameraPose pose;
  OSMesaContext gl = nullptr;
  std::vector<uint8_t> window;     // OSMesa's default framebuffer (RGBA); frames use the FBO
  std::vector<uint8_t> bottom_up;  // mjr_readPixels output, bottom row first
  mjvScene scene;
  mjvCamera camera;
  mjvOption option;
  mjrContext context;
  int mocap_body = -1, grip_site = -1;
};

EpisodeRenderer::EpisodeRenderer(TaskId task, const RenderOptions& options,
                                 const std::string& model_dir) {
  if (options.width <= 0 || options.height <= 0 || options.width % 2 != 0 ||
      options.height % 2 != 0) {
    throw std::invalid_argument("EpisodeRenderer: width and height must be positive and even");
  }
  CheckGlLoaderWillPickOsMesa();
  impl_ = std::make_unique<Impl>(task, options, model_dir);
  Impl& r = *impl_;
  r.pose = options.camera.value_or(DefaultCamera(task));
  r.window.resize(4 * static_cast<size_t>(options.width) * static_cast<size_t>(options.height));
  r.bottom_up.resize(3 * static_cast<size_t>(options.width) * static_cast<size_t>(options.height));
  // RGBA, 24-bit depth, 8-bit stencil, no accumulation buffer.
  r.gl = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (r.gl == nullptr) throw std::runtime_error("EpisodeRenderer: OSMesaCreateContextExt failed");
  try {
    r.MakeCurrent();
  } catch (...) {
    OSMesaDestroyContext(r.gl);
    throw;
  }

  // The off-screen buffer takes its size from the model: use a copy sized to the options.
  mjModel* sized = mj_copyModel(nullptr, r.env.model());
  sized->vis.global.offwidth = options.width;
  sized->vis.global.offheight = options.height;
  mjr_defaultContext(&r.context);
  mjr_makeContext(sized, &r.context, mjFONTSCALE_100);
  mj_deleteModel(sized);
  mjr_setBuffer(mjFB_OFFSCREEN, &r.context);
  if (r.context.currentBuffer != mjFB_OFFSCREEN) {
    mjr_freeContext(&r.context);
    OSMesaDestroyContext(r.gl);
    throw std::runtime_error("EpisodeRenderer: no off-screen framebuffer in this GL context");
  }

  mjv_defaultScene(&r.scene);
  mjv_makeScene(r.env.model(), &r.scene, kMaxSceneGeoms);
  mjv_defaultOption(&r.option);
  mjv_defaultCamera(&r.camera);
  r.camera.type = mjCAMERA_FREE;
  r.camera.distance = r.pose.distance;
  r.camera.azimuth = r.pose.azimuth;
  r.camera.elevation = r.pose.elevation;
  for (int k = 0; k < 3; ++k) r.camera.lookat[k] = r.pose.lookat[static_cast<size_t>(k)];
  r.mocap_body = mj_name2id(r.env.model(), mjOBJ_BODY, "robot0:mocap");
  r.grip_site = mj_name2id(r.env.model(), mjOBJ_SITE, "robot0:grip");
}

EpisodeRenderer::~EpisodeRenderer() {
  if (!impl_) return;
  impl_->MakeCurrent();
  mjv_freeScene(&impl_->scene);
  mjr_freeContext(&impl_->context);
  OSMesaDestroyContext(impl_->gl);
}

TaskId EpisodeRenderer::task() const { return impl_->env.task(); }
int EpisodeRenderer::nq() const { return impl_->env.nq(); }
int EpisodeRenderer::width() const { return impl_->options.width; }
int EpisodeRenderer::height() const { return impl_->options.height; }

// ---------------------------------------------------------------------------------------------
// Frames
// ---------------------------------------------------------------------------------------------

namespace {

void DrawOverlay(const OverlayText& text, const mjrRect& viewport, const mjrContext* context) {
  const EpisodeLabel& l = text.label;
  char kind[64];
  if (l.evaluation == 0) {
    std::snprintf(kind, sizeof(kind), "training");
  } else {
    std::snprintf(kind, sizeof(kind), "EVALUATION %d, ep %d", l.evaluation, l.eval_episode);
  }
  const char* source = text.step == 0 ? "-" : text.source == 1 ? "Bayesian" : "policy";
  char values[384];
  std::snprintf(values, sizeof(values), "%s\n%lld\n%d / %d\n%.1f\n%s\n%s", kind,
                static_cast<long long>(l.episode), text.step, kMaxEpisodeSteps, text.return_so_far,
                text.success ? "yes" : "no", source);
  mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport,
              "run\nepisode\nstep\nreturn\nsuccess\naction", values, context);
  std::snprintf(values, sizeof(values), "%s\n%s\n%.4f\n%.4f\n%.4f",
                l.algorithm.empty() ? "-" : l.algorithm.c_str(), l.bayes ? "on" : "off",
                text.uncertainty[0], text.uncertainty[1], text.uncertainty[2]);
  mjr_overlay(mjFONT_NORMAL, mjGRID_TOPRIGHT, viewport,
              "algorithm\nBayes\nU_model\nU_aleatoric\nU_reward", values, context);
}

}  // namespace

void EpisodeRenderer::RenderFrame(const double* qpos, const double* desired_goal,
                                  const OverlayText* overlay, uint8_t* rgb) {
  Impl& r = *impl_;
  if (!AllFinite(qpos, r.env.nq()) || !AllFinite(desired_goal, kGoalDim)) {
    throw std::invalid_argument("EpisodeRenderer: qpos or goal is not finite");
  }
  r.env.SetRenderState(qpos, desired_goal);
  r.MakeCurrent();
  mjr_setBuffer(mjFB_OFFSCREEN, &r.context);
  // mjv_updateScene only reads the data (its parameter is not const in MuJoCo 2.2).
  mjv_updateScene(r.env.model(), const_cast<mjData*>(r.env.data()), &r.option, nullptr, &r.camera,
                  mjCAT_ALL, &r.scene);
  r.PlaceMocapMarker();
  const mjrRect viewport{0, 0, r.options.width, r.options.height};
  mjr_render(viewport, &r.scene, &r.context);
  if (overlay != nullptr) DrawOverlay(*overlay, viewport, &r.context);
  mjr_readPixels(r.bottom_up.data(), nullptr, viewport, &r.context);
  // GL rows run bottom-up; video rows top-down.
  const size_t row = 3 * static_cast<size_t>(r.options.width);
  for (int y = 0; y < r.options.height; ++y) {
    const uint8_t* src = r.bottom_up.data() + row * static_cast<size_t>(r.options.height - 1 - y);
    std::copy(src, src + row, rgb + row * static_cast<size_t>(y));
  }
}

EpisodeVideo EpisodeRenderer::RenderEpisode(int64_t episode,
                                            const std::vector<EpisodeFrame>& frames,
                                            const std::string& path, const VideoOptions& video) {
  EpisodeLabel label;
  label.episode = episode;
  return RenderEpisode(label, frames, path, video);
}

EpisodeVideo EpisodeRenderer::RenderEpisode(const EpisodeLabel& label,
                                            const std::vector<EpisodeFrame>& frames,
                                            const std::string& path, const VideoOptions& video) {
  if (frames.empty()) throw std::invalid_argument("EpisodeRenderer: episode has no frames");
  for (const EpisodeFrame& f : frames) {
    if (static_cast<int>(f.qpos.size()) != nq()) {
      throw std::invalid_argument("EpisodeRenderer: frame " + std::to_string(f.step) + " has " +
                                  std::to_string(f.qpos.size()) + " qpos values, model nq " +
                                  std::to_string(nq()));
    }
  }
  VideoOptions sized = video;
  sized.width = width();
  sized.height = height();
  VideoWriter writer(path, sized);
  std::vector<uint8_t> rgb(3 * static_cast<size_t>(width()) * static_cast<size_t>(height()));
  EpisodeVideo result;
  for (const EpisodeFrame& f : frames) {
    result.episode_return += f.reward;
    const OverlayText text{label,     f.step,        result.episode_return,
                           f.success, f.uncertainty, f.source};
    RenderFrame(f.qpos.data(), f.desired_goal.data(), impl_->options.overlay ? &text : nullptr,
                rgb.data());
    writer.WriteFrame(rgb.data());
  }
  writer.Close();
  result.num_frames = writer.frames_written();
  result.success = frames.back().success;
  result.codec = writer.codec_name();
  return result;
}

}  // namespace bdrl::sim
