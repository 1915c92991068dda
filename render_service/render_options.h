// The render.* keys of a run's configuration: how the run's bdrl-render works. bdrl-agent writes
// them into the run's config.yaml (and checks them); bdrl-launch reads them back from the
// agent's effective configuration and passes them to bdrl-render as its options.
#pragma once

#include "common/config_schema.h"

namespace bdrl::sim {

// Defaults are those of a run under bdrl-launch (a bare bdrl-render keeps only 4 episodes
// waiting).
struct RenderRunOptions {
  int nice = 10;        // nice value of the render thread (0: unchanged)
  int max_queue = 256;  // finished episodes waiting to render; more are dropped whole
};

// Binds the render.* keys.
void AddRenderKeys(ConfigSchema* schema, RenderRunOptions* options);
// Range checks (bdrl-render's own: nice 0..19, max_queue 1..1024); throws ConfigError naming the
// key.
void ValidateRenderOptions(const RenderRunOptions& options);

}  // namespace bdrl::sim
