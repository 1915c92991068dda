// The whole of a file the test's children wrote (empty when it does not exist yet).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

namespace bdrl::testing {

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace bdrl::testing
