#include "common/nn/serialize.h"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace bdrl::nn {
namespace {

constexpr char kMagic[8] = {'B', 'D', 'R', 'L', 'N', 'N', '0', '2'};
constexpr std::size_t kMagicPrefix = 6;  // "BDRLNN": any format version of these files

// ---------------------------------------------------------------------------------------------
// Encoding

void PutU32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

void PutU64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

void PutFloat(std::string& out, float f) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &f, sizeof bits);
  PutU32(out, bits);
}

void CheckEntry(const NamedTensor& t) {
  const bool ok = t.dtype == DType::kFloat32  ? t.tensor != nullptr
                  : t.dtype == DType::kInt64  ? t.i64 != nullptr || t.count == 0
                  : t.dtype == DType::kUint64 ? t.u64 != nullptr || t.count == 0
                                              : false;
  if (!ok) throw std::logic_error("tensor entry '" + t.name + "' has no values");
}

std::string Encode(const std::vector<NamedTensor>& tensors) {
  std::string out(kMagic, sizeof kMagic);
  PutU32(out, kTensorFormatVersion);
  PutU32(out, static_cast<std::uint32_t>(tensors.size()));
  for (const NamedTensor& t : tensors) {
    CheckEntry(t);
    PutU32(out, static_cast<std::uint32_t>(t.name.size()));
    out += t.name;
    PutU32(out, static_cast<std::uint32_t>(t.dtype));
    if (t.dtype == DType::kFloat32) {
      PutU32(out, 2);
      PutU32(out, static_cast<std::uint32_t>(t.tensor->rows()));
      PutU32(out, static_cast<std::uint32_t>(t.tensor->cols()));
    } else {
      PutU32(out, 1);
      PutU32(out, static_cast<std::uint32_t>(t.count));
    }
  }
  for (const NamedTensor& t : tensors) {
    if (t.dtype == DType::kFloat32) {
      const float* p = t.tensor->data();
      for (Index i = 0; i < t.tensor->size(); ++i) PutFloat(out, p[i]);
    } else if (t.dtype == DType::kInt64) {
      for (std::size_t i = 0; i < t.count; ++i) PutU64(out, static_cast<std::uint64_t>(t.i64[i]));
    } else {
      for (std::size_t i = 0; i < t.count; ++i) PutU64(out, t.u64[i]);
    }
  }
  PutU32(out, Crc32(out.data(), out.size()));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Decoding

class Reader {
 public:
  Reader(const std::string& path, const std::string& bytes, std::size_t end, std::size_t start = 0)
      : path_(path), bytes_(bytes), end_(end), pos_(start) {}

  std::uint32_t U32(const char* what) {
    Need(4, what);
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) {
      v |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes_[pos_ + i])) << (8 * i);
    }
    pos_ += 4;
    return v;
  }
  std::uint64_t U64() {
    Need(8, "entry data");
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) {
      v |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes_[pos_ + i])) << (8 * i);
    }
    pos_ += 8;
    return v;
  }
  float Float() {
    const std::uint32_t bits = U32("entry data");
    float f = 0.0f;
    std::memcpy(&f, &bits, sizeof f);
    return f;
  }
  std::string Bytes(std::size_t n, const char* what) {
    Need(n, what);
    std::string s = bytes_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  std::size_t remaining() const { return end_ - pos_; }
  std::size_t pos() const { return pos_; }
  [[noreturn]] void Fail(const std::string& msg) const {
    throw std::runtime_error(path_ + ": " + msg);
  }

 private:
  void Need(std::size_t n, const char* what) const {
    if (remaining() < n) Fail(std::string("truncated or corrupt file (ends inside ") + what + ")");
  }
  const std::string& path_;
  const std::string& bytes_;
  std::size_t end_;
  std::size_t pos_;
};

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error(path + ": cannot open for reading");
  std::string bytes(static_cast<std::size_t>(in.tellg()), '\0');
  in.seekg(0);
  if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()))) {
    throw std::runtime_error(path + ": read failed");
  }
  return bytes;
}

std::string Shape(const std::vector<std::uint32_t>& shape) {
  std::string s = shape.size() == 1 ? "[" : "";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    s += (i == 0 ? "" : "x") + std::to_string(shape[i]);
  }
  return shape.size() == 1 ? s + "]" : s;
}

std::vector<std::uint32_t> ShapeOf(const NamedTensor& t) {
  if (t.dtype == DType::kFloat32) {
    return {static_cast<std::uint32_t>(t.tensor->rows()),
            static_cast<std::uint32_t>(t.tensor->cols())};
  }
  return {static_cast<std::uint32_t>(t.count)};
}

std::size_t ElementBytes(DType dtype) { return dtype == DType::kFloat32 ? 4 : 8; }

// ---------------------------------------------------------------------------------------------
// Atomic write

void WriteAll(int fd, const std::string& bytes, const std::string& tmp) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::runtime_error(tmp + ": write failed: " + std::strerror(errno));
    done += static_cast<std::size_t>(n);
  }
}

void SyncDirectory(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;  // best effort: the rename itself already happened
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

std::uint32_t Crc32(const void* data, std::size_t size, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xffu] ^ (crc >> 8);
  return ~crc;
}

void SaveTensors(const std::string& path, const std::vector<NamedTensor>& tensors) {
  const std::string bytes = Encode(tensors);
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(tmp + ": cannot create: " + std::strerror(errno));
  try {
    WriteAll(fd, bytes, tmp);
    if (::fsync(fd) != 0) throw std::runtime_error(tmp + ": fsync failed: " + std::strerror(errno));
  } catch (...) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  if (::close(fd) != 0 || ::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": cannot replace with " + tmp + ": " + err);
  }
  SyncDirectory(path);
}

namespace {

// A validated file: magic, version, header, payload size and checksum all checked.
struct ParsedFile {
  std::string bytes;
  std::vector<TensorInfo> info;
  std::size_t payload_pos = 0;  // offset of the first payload element
};

ParsedFile ParseFile(const std::string& path) {
  ParsedFile f;
  f.bytes = ReadFile(path);
  const std::string& bytes = f.bytes;
  if (bytes.size() >= sizeof kMagic && std::memcmp(bytes.data(), kMagic, kMagicPrefix) != 0) {
    throw std::runtime_error(path + ": bad magic (not a BDRLNN tensor file)");
  }
  if (bytes.size() < sizeof kMagic + 12) {
    throw std::runtime_error(path + ": truncated file (" + std::to_string(bytes.size()) +
                             " bytes)");
  }
  Reader reader(path, bytes, bytes.size() - 4);
  reader.Bytes(sizeof kMagic, "magic");
  const std::uint32_t version = reader.U32("version");
  if (version != kTensorFormatVersion) {
    reader.Fail("checkpoint format v" + std::to_string(version) + "; this build reads v" +
                std::to_string(kTensorFormatVersion));
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    reader.Fail("bad magic (not a BDRLNN02 tensor file)");
  }
  const std::uint32_t count = reader.U32("entry count");
  std::uint64_t payload_bytes = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    TensorInfo t;
    const std::uint32_t name_len = reader.U32("entry header");
    if (name_len > reader.remaining()) reader.Fail("truncated or corrupt file (entry header)");
    t.name = reader.Bytes(name_len, "entry name");
    const std::uint32_t dtype = reader.U32("entry dtype");
    if (dtype < static_cast<std::uint32_t>(DType::kFloat32) ||
        dtype > static_cast<std::uint32_t>(DType::kUint64)) {
      reader.Fail("corrupt file (entry '" + t.name + "' has unknown dtype " +
                  std::to_string(dtype) + ")");
    }
    t.dtype = static_cast<DType>(dtype);
    const std::uint32_t rank = reader.U32("entry rank");
    if (rank != (t.dtype == DType::kFloat32 ? 2u : 1u)) {
      reader.Fail("corrupt file (entry '" + t.name + "' of dtype " + DTypeName(t.dtype) +
                  " has rank " + std::to_string(rank) + ")");
    }
    for (std::uint32_t d = 0; d < rank; ++d) t.shape.push_back(reader.U32("entry shape"));
    payload_bytes += t.size() * ElementBytes(t.dtype);
    f.info.push_back(std::move(t));
  }
  if (payload_bytes != reader.remaining()) {
    reader.Fail("truncated or corrupt file (" + std::to_string(reader.remaining()) +
                " payload bytes, header declares " + std::to_string(payload_bytes) + ")");
  }
  f.payload_pos = reader.pos();
  const std::size_t crc_pos = bytes.size() - 4;
  std::uint32_t stored_crc = 0;
  for (int i = 0; i < 4; ++i) {
    stored_crc |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[crc_pos + i]))
                  << (8 * i);
  }
  if (Crc32(bytes.data(), crc_pos) != stored_crc) reader.Fail("checksum mismatch (corrupt file)");
  return f;
}

}  // namespace

std::uint64_t TensorInfo::size() const {
  std::uint64_t n = 1;
  for (std::uint32_t d : shape) n *= d;
  return n;
}

const TensorInfo* FindTensor(const std::vector<TensorInfo>& info, const std::string& name) {
  for (const TensorInfo& i : info) {
    if (i.name == name) return &i;
  }
  return nullptr;
}

const TensorInfo& RequireTensor(const std::string& path, const std::vector<TensorInfo>& info,
                                const std::string& name, DType dtype) {
  const TensorInfo* t = FindTensor(info, name);
  if (t == nullptr) throw std::runtime_error(path + ": no entry '" + name + "'");
  if (t->dtype != dtype) {
    throw std::runtime_error(path + ": entry '" + name + "' is " + DTypeName(t->dtype) +
                             ", expected " + DTypeName(dtype));
  }
  return *t;
}

std::vector<TensorInfo> ReadTensorInfo(const std::string& path) { return ParseFile(path).info; }

void LoadTensors(const std::string& path, const std::vector<NamedTensor>& tensors) {
  const ParsedFile f = ParseFile(path);
  const std::vector<TensorInfo>& info = f.info;
  Reader reader(path, f.bytes, f.bytes.size() - 4, f.payload_pos);
  // Match against the destinations before decoding any value.
  if (info.size() != tensors.size()) {
    reader.Fail("file holds " + std::to_string(info.size()) + " tensors, expected " +
                std::to_string(tensors.size()));
  }
  for (std::size_t i = 0; i < tensors.size(); ++i) {
    const NamedTensor& dst = tensors[i];
    CheckEntry(dst);
    if (info[i].name != dst.name) {
      reader.Fail("tensor " + std::to_string(i) + " is '" + info[i].name + "', expected '" +
                  dst.name + "'");
    }
    if (info[i].dtype != dst.dtype) {
      reader.Fail("dtype mismatch for '" + dst.name + "': file " + DTypeName(info[i].dtype) +
                  ", expected " + DTypeName(dst.dtype));
    }
    if (info[i].shape != ShapeOf(dst)) {
      reader.Fail("shape mismatch for '" + dst.name + "': file " + Shape(info[i].shape) +
                  ", expected " + Shape(ShapeOf(dst)));
    }
  }
  std::vector<Matrix> floats;
  std::vector<std::vector<std::uint64_t>> words;  // int64 and uint64 entries, as bits
  for (const TensorInfo& t : info) {
    if (t.dtype == DType::kFloat32) {
      Matrix m(t.shape[0], t.shape[1]);
      for (Index j = 0; j < m.size(); ++j) m.data()[j] = reader.Float();
      floats.push_back(std::move(m));
    } else {
      std::vector<std::uint64_t> w(t.shape[0]);
      for (std::uint64_t& v : w) v = reader.U64();
      words.push_back(std::move(w));
    }
  }
  std::size_t next_float = 0, next_words = 0;
  for (const NamedTensor& dst : tensors) {
    if (dst.dtype == DType::kFloat32) {
      *dst.tensor = floats[next_float++];
      continue;
    }
    const std::vector<std::uint64_t>& w = words[next_words++];
    for (std::size_t j = 0; j < w.size(); ++j) {
      if (dst.dtype == DType::kInt64) {
        dst.i64[j] = static_cast<std::int64_t>(w[j]);  // two's complement, as written
      } else {
        dst.u64[j] = w[j];
      }
    }
  }
}

std::vector<std::uint64_t> DoubleBits(const std::vector<double>& values) {
  std::vector<std::uint64_t> bits(values.size());
  std::memcpy(bits.data(), values.data(), sizeof(double) * values.size());
  return bits;
}

std::vector<double> DoublesFromBits(const std::vector<std::uint64_t>& bits) {
  std::vector<double> values(bits.size());
  std::memcpy(values.data(), bits.data(), sizeof(double) * bits.size());
  return values;
}

std::vector<std::uint64_t> RngState(const Rng& rng) {
  std::ostringstream out;
  out << rng;  // the standard's textual state: 312 words, then the position
  std::istringstream in(out.str());
  std::vector<std::uint64_t> words;
  std::uint64_t w = 0;
  while (in >> w) words.push_back(w);
  if (words.size() != kRngStateWords) {
    throw std::logic_error("RngState: unexpected mt19937_64 state of " +
                           std::to_string(words.size()) + " words");
  }
  return words;
}

void SetRngState(const std::vector<std::uint64_t>& state, Rng* rng) {
  if (state.size() != kRngStateWords) {
    throw std::runtime_error("RNG state of " + std::to_string(state.size()) + " words, expected " +
                             std::to_string(kRngStateWords));
  }
  std::ostringstream text;
  for (std::uint64_t w : state) text << w << ' ';
  std::istringstream in(text.str());
  Rng restored;
  in >> restored;
  if (in.fail()) throw std::runtime_error("RNG state does not parse");
  *rng = restored;
}

}  // namespace bdrl::nn
