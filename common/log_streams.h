// The services' console logging: messages below warn go to standard output, warnings and
// errors to standard error, so a failed start names its cause on stderr (where a caller
// capturing stdout, such as bdrl-launch's --print-config probe, still shows it).
#pragma once

namespace bdrl {

// Replaces spdlog's default logger (all on stdout) by the split one; call first in main().
void SplitLogStreams();

}  // namespace bdrl
