// SIGINT / SIGTERM set a stop flag that service loops poll; installed without SA_RESTART so a
// blocking poll() returns EINTR at once.
#pragma once

namespace bdrl {

void InstallStopHandlers();
bool StopRequested();
int StopSignal();  // the signal that asked to stop, 0 if none
void RequestStop();

}  // namespace bdrl
