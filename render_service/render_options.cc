#include "render_service/render_options.h"

#include <string>

namespace bdrl::sim {

void AddRenderKeys(ConfigSchema* s, RenderRunOptions* o) {
  s->Add("render.nice", &o->nice, "nice value of bdrl-render's render thread (0: unchanged)");
  s->Add("render.max_queue", &o->max_queue,
         "recorded episodes waiting to render; more are dropped whole");
}

void ValidateRenderOptions(const RenderRunOptions& o) {
  const auto require = [](bool ok, const std::string& key, const std::string& why) {
    if (!ok) throw ConfigError("bad value for key 'render." + key + "': " + why);
  };
  require(o.nice >= 0 && o.nice <= 19, "nice", "must be in 0..19");
  require(o.max_queue >= 1 && o.max_queue <= 1024, "max_queue", "must be in 1..1024");
}

}  // namespace bdrl::sim
