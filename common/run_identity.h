// A run's identity: its name (the run folder's name and every service's run id), the hash of
// its config.yaml and the revision of the code that ran it, as summary.json records them.
#pragma once

#include <cstdint>
#include <ctime>
#include <string>

namespace bdrl {

// The one run-name format: <task>__<algorithm>[_bayes]__<seed>[__<tag>]. bdrl-agent and
// bdrl-launch tag a run with its start time (RunStamp); a tag of "" leaves the field out (so
// scripts/reproduce.sh finds its finished runs again). Throws std::invalid_argument when a field
// is empty (task, algorithm) or holds "__" or '/', which would make the name ambiguous.
std::string MakeRunName(const std::string& task, const std::string& algorithm, bool bayes,
                        int64_t seed, const std::string& tag);
// YYYYMMDD-HHMMSS in UTC.
std::string RunStamp(std::time_t t);
// FNV-1a (64 bit) of `bytes` as 16 lower-case hex digits.
std::string Fnv1a64Hex(const std::string& bytes);
// Replaces `path` with `bytes` through a rename, so a reader (a restarted bdrl-uncertainty
// reading the run's config.yaml) never sees a half-written file. Throws std::runtime_error.
void WriteFileAtomically(const std::string& path, const std::string& bytes);
// The source tree's commit at build time ("-dirty" with uncommitted changes), or "unknown".
const char* GitRevision();

}  // namespace bdrl
