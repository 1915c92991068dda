// Every bdrl message type's validator and decoder (every typed subscriber of every service goes
// through DecodeLcm): bytes that pass validation must decode, and what decodes must encode back
// to bytes that pass validation and decode to the same encoding.
#include <vector>

#include "fuzz/fuzz_input.h"
#include "fuzz/message_types.h"
#include "lcmtypes/lcm_validate.h"

namespace {

template <typename Msg>
void RoundTrip(const uint8_t* data, size_t size) {
  Msg msg;
  const bdrl::LcmCheck check = bdrl::DecodeLcm(data, size, &msg);
  if (!check.ok()) return;
  const int encoded_size = msg.getEncodedSize();
  bdrl::fuzz::Require(encoded_size > 0, "decoded message has an encoded size");
  std::vector<uint8_t> bytes(static_cast<size_t>(encoded_size));
  bdrl::fuzz::Require(msg.encode(bytes.data(), 0, encoded_size) == encoded_size,
                      "decoded message encodes");
  Msg again;
  bdrl::fuzz::Require(bdrl::DecodeLcm(bytes.data(), bytes.size(), &again).ok(),
                      "re-encoded message passes validation");
  std::vector<uint8_t> bytes2(bytes.size());
  bdrl::fuzz::Require(
      again.encode(bytes2.data(), 0, encoded_size) == encoded_size && bytes2 == bytes,
      "decode(encode(m)) encodes to the same bytes");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const bdrl::fuzz::FuzzInput in(data, size);
  bdrl::fuzz::ForMessageType(in.selector, [&](auto tag) {
    using Msg = typename decltype(tag)::type;
    RoundTrip<Msg>(in.payload, in.payload_size);
  });
  return 0;
}
