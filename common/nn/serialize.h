#pragma once

// Named-tensor files (networks, optimiser state, checkpoints).
//
// Layout, all integers and floats little-endian:
//   "BDRLNN01"                      8-byte magic
//   u32 version (1), u32 count
//   count x { u32 name_len, name bytes, u32 rows, u32 cols }
//   count x { rows * cols float32, row-major }
//   u32 CRC-32 (IEEE 802.3) of every byte before it
//
// Files are written atomically: a temporary file in the same directory, fsync, rename, fsync of
// the directory. Loading validates everything (magic, version, sizes, checksum, names, shapes)
// before touching a destination tensor, so a failed load leaves them all unchanged.

#include <cstdint>
#include <string>
#include <vector>

#include "common/nn/rng.h"
#include "common/nn/tensor.h"

namespace bdrl::nn {

/// Writes the tensors to `path` atomically.
/// @throws std::runtime_error if the file cannot be written.
void SaveTensors(const std::string& path, const std::vector<NamedTensor>& tensors);

/// Reads `path` into the tensors; names, order and shapes must match the file exactly.
/// @throws std::runtime_error (message starts with the path) on a missing, truncated or corrupt
/// file, a wrong magic or version, or a name or shape mismatch; no tensor is modified then.
void LoadTensors(const std::string& path, const std::vector<NamedTensor>& tensors);

struct TensorInfo {
  std::string name;
  std::uint32_t rows = 0, cols = 0;
};
/// The names and shapes in `path`, in order, after validating the whole file as LoadTensors
/// does (for tensors whose size the file decides, such as a replay buffer's).
/// @throws std::runtime_error as LoadTensors.
std::vector<TensorInfo> ReadTensorInfo(const std::string& path);
/// The entry of `info` named `name`, or null (which tensors an older file lacks).
const TensorInfo* FindTensor(const std::vector<TensorInfo>& info, const std::string& name);

/// Exact encodings of 64-bit state as tensors (1 x 4n): each word as four 16-bit pieces, whole
/// numbers that float32 holds exactly, so checkpoints restore doubles and RNG states bit for bit.
Matrix PackWords(const std::vector<std::uint64_t>& words);
/// @throws std::runtime_error when an entry is not a 16-bit piece or the size is not 4n.
std::vector<std::uint64_t> UnpackWords(const Matrix& packed);
Matrix PackDoubles(const std::vector<double>& values);
std::vector<double> UnpackDoubles(const Matrix& packed);
/// The full std::mt19937_64 state (312 words and the position): kRngStateWords words.
constexpr int kRngStateWords = 313;
Matrix PackRng(const Rng& rng);
void UnpackRng(const Matrix& packed, Rng* rng);  // throws std::runtime_error on a bad state

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320) of `size` bytes, continuing from crc.
std::uint32_t Crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

}  // namespace bdrl::nn
