// A libFuzzer input split into a selector byte and the payload that follows it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace bdrl::fuzz {

struct FuzzInput {
  FuzzInput(const uint8_t* data, size_t size)
      : selector(size > 0 ? data[0] : 0),
        payload(size > 0 ? data + 1 : data),
        payload_size(size > 0 ? size - 1 : 0) {}
  uint8_t selector;
  const uint8_t* payload;
  size_t payload_size;
};

// A property the harness checks; a violation is a finding, reported as a crash.
inline void Require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz property violated: %s\n", what);
    std::abort();
  }
}

}  // namespace bdrl::fuzz
