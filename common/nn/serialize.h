#pragma once

// Named-tensor files (networks, optimiser state, checkpoints) of typed entries.
//
// Layout (format v2), all integers and floats little-endian:
//   "BDRLNN02"                      8-byte magic
//   u32 version (2), u32 count
//   count x { u32 name_len, name bytes, u32 dtype (DType), u32 rank (1 or 2), rank x u32 dim }
//   count x { the entry's elements, row-major: float32 4 bytes, int64 / uint64 8 bytes }
//   u32 CRC-32 (IEEE 802.3) of every byte before it
// Float32 entries are matrices (rank 2), int64 / uint64 entries arrays (rank 1): counters,
// random-stream states, and doubles as their IEEE-754 bits. Files of format v1 (float32 only)
// are rejected with the version in the message.
//
// Files are written atomically: a temporary file in the same directory, fsync, rename, fsync of
// the directory. Loading validates everything (magic, version, sizes, checksum, names, dtypes,
// shapes) before touching a destination, so a failed load leaves them all unchanged.

#include <cstdint>
#include <string>
#include <vector>

#include "common/nn/rng.h"
#include "common/nn/tensor.h"

namespace bdrl::nn {

constexpr std::uint32_t kTensorFormatVersion = 2;

/// Writes the entries to `path` atomically.
/// @throws std::runtime_error if the file cannot be written.
void SaveTensors(const std::string& path, const std::vector<NamedTensor>& tensors);

/// Reads `path` into the entries; names, order, dtypes and shapes must match the file exactly.
/// @throws std::runtime_error (message starts with the path) on a missing, truncated or corrupt
/// file, a wrong magic or format version, or a name, dtype or shape mismatch; nothing is
/// modified then.
void LoadTensors(const std::string& path, const std::vector<NamedTensor>& tensors);

struct TensorInfo {
  std::string name;
  DType dtype = DType::kFloat32;
  std::vector<std::uint32_t> shape;  // [rows, cols] for float32, [count] for int64 / uint64
  std::uint64_t size() const;        // number of elements
};
/// The entries of `path`, in order, after validating the whole file as LoadTensors does (for
/// entries whose size the file decides, such as a replay buffer's).
/// @throws std::runtime_error as LoadTensors.
std::vector<TensorInfo> ReadTensorInfo(const std::string& path);
/// The entry of `info` named `name`, or null.
const TensorInfo* FindTensor(const std::vector<TensorInfo>& info, const std::string& name);
/// The entry of `info` named `name`, which must have `dtype` (and rank 2 for float32, else 1).
/// @throws std::runtime_error starting with `path` when it is missing or of another dtype.
const TensorInfo& RequireTensor(const std::string& path, const std::vector<TensorInfo>& info,
                                const std::string& name, DType dtype);

/// Doubles as their IEEE-754 bits, for uint64 entries: exact, NaN payloads included.
std::vector<std::uint64_t> DoubleBits(const std::vector<double>& values);
std::vector<double> DoublesFromBits(const std::vector<std::uint64_t>& bits);
/// The full std::mt19937_64 state (312 words and the position): kRngStateWords words.
constexpr std::size_t kRngStateWords = 313;
std::vector<std::uint64_t> RngState(const Rng& rng);
/// @throws std::runtime_error on a state of the wrong size or one that does not parse.
void SetRngState(const std::vector<std::uint64_t>& state, Rng* rng);

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320) of `size` bytes, continuing from crc.
std::uint32_t Crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

}  // namespace bdrl::nn
