#include "common/run_identity.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace bdrl {
namespace {

void CheckField(const std::string& what, const std::string& value, bool may_be_empty) {
  if ((!may_be_empty && value.empty()) || value.find("__") != std::string::npos ||
      value.find('/') != std::string::npos) {
    throw std::invalid_argument("run name: bad " + what + " '" + value +
                                "' (empty, or holds \"__\" or '/')");
  }
}

}  // namespace

std::string MakeRunName(const std::string& task, const std::string& algorithm, bool bayes,
                        int64_t seed, const std::string& tag) {
  CheckField("task", task, false);
  CheckField("algorithm", algorithm, false);
  CheckField("tag", tag, true);
  std::string name =
      task + "__" + algorithm + (bayes ? "_bayes" : "") + "__" + std::to_string(seed);
  if (!tag.empty()) name += "__" + tag;
  return name;
}

std::string RunStamp(std::time_t t) {
  std::tm utc{};
  gmtime_r(&t, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &utc);
  return stamp;
}

std::string Fnv1a64Hex(const std::string& bytes) {
  uint64_t h = 14695981039346656037ull;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

void WriteFileAtomically(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << bytes;
    out.close();
    if (!out) throw std::runtime_error("cannot write " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + ec.message());
}

}  // namespace bdrl
