// Opening a written file for the user: a viewer is used only when a display exists ($DISPLAY
// or $WAYLAND_DISPLAY) and one of the known programs is on $PATH; otherwise the caller just
// prints the path.
#pragma once

#include <string>
#include <vector>

namespace bdrl::review {

struct ViewerEnvironment {
  std::string display, wayland_display, path;  // $DISPLAY, $WAYLAND_DISPLAY, $PATH

  static ViewerEnvironment FromProcess();
};

// The command that shows `file` (a video when it ends in .mp4, else a picture): the first
// program found of xdg-open, then mpv, ffplay, vlc for videos or feh, eog, display, mpv,
// ffplay for pictures; empty without a display or a program.
std::vector<std::string> ViewerCommand(const std::string& file, const ViewerEnvironment& env);

// Starts the command detached (its own session, no terminal I/O) and does not wait for it.
// @throws std::runtime_error when it cannot be started.
void StartDetached(const std::vector<std::string>& command);

}  // namespace bdrl::review
