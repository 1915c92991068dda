#include "common/nn/serialize.h"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace bdrl::nn {
namespace {

constexpr char kMagic[8] = {'B', 'D', 'R', 'L', 'N', 'N', '0', '1'};
constexpr std::uint32_t kVersion = 1;

// ---------------------------------------------------------------------------------------------
// Encoding

void PutU32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

void PutFloat(std::string& out, float f) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &f, sizeof bits);
  PutU32(out, bits);
}

std::string Encode(const std::vector<NamedTensor>& tensors) {
  std::string out(kMagic, sizeof kMagic);
  PutU32(out, kVersion);
  PutU32(out, static_cast<std::uint32_t>(tensors.size()));
  for (const NamedTensor& t : tensors) {
    PutU32(out, static_cast<std::uint32_t>(t.name.size()));
    out += t.name;
    PutU32(out, static_cast<std::uint32_t>(t.tensor->rows()));
    PutU32(out, static_cast<std::uint32_t>(t.tensor->cols()));
  }
  for (const NamedTensor& t : tensors) {
    const float* p = t.tensor->data();
    for (Index i = 0; i < t.tensor->size(); ++i) PutFloat(out, p[i]);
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
  float Float() {
    const std::uint32_t bits = U32("tensor data");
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

std::string Shape(std::uint64_t rows, std::uint64_t cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}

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
  std::vector<std::string> names;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> shapes;
  std::size_t payload_pos = 0;  // offset of the first payload float
};

ParsedFile ParseFile(const std::string& path) {
  ParsedFile f;
  f.bytes = ReadFile(path);
  const std::string& bytes = f.bytes;
  if (bytes.size() >= sizeof kMagic && std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    throw std::runtime_error(path + ": bad magic (not a BDRLNN01 tensor file)");
  }
  if (bytes.size() < sizeof kMagic + 12) {
    throw std::runtime_error(path + ": truncated file (" + std::to_string(bytes.size()) +
                             " bytes)");
  }
  Reader reader(path, bytes, bytes.size() - 4);
  reader.Bytes(sizeof kMagic, "magic");
  const std::uint32_t version = reader.U32("version");
  if (version != kVersion) reader.Fail("unsupported version " + std::to_string(version));
  const std::uint32_t count = reader.U32("tensor count");
  std::uint64_t payload_floats = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::uint32_t name_len = reader.U32("tensor header");
    if (name_len > reader.remaining()) reader.Fail("truncated or corrupt file (tensor header)");
    f.names.push_back(reader.Bytes(name_len, "tensor name"));
    const std::uint32_t rows = reader.U32("tensor shape");
    const std::uint32_t cols = reader.U32("tensor shape");
    f.shapes.emplace_back(rows, cols);
    payload_floats += static_cast<std::uint64_t>(rows) * cols;
  }
  if (payload_floats * 4 != reader.remaining()) {
    reader.Fail("truncated or corrupt file (" + std::to_string(reader.remaining()) +
                " payload bytes, header declares " + std::to_string(payload_floats * 4) + ")");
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

const TensorInfo* FindTensor(const std::vector<TensorInfo>& info, const std::string& name) {
  for (const TensorInfo& i : info) {
    if (i.name == name) return &i;
  }
  return nullptr;
}

std::vector<TensorInfo> ReadTensorInfo(const std::string& path) {
  const ParsedFile f = ParseFile(path);
  std::vector<TensorInfo> info;
  for (std::size_t i = 0; i < f.names.size(); ++i) {
    info.push_back({f.names[i], f.shapes[i].first, f.shapes[i].second});
  }
  return info;
}

void LoadTensors(const std::string& path, const std::vector<NamedTensor>& tensors) {
  const ParsedFile f = ParseFile(path);
  const std::vector<std::string>& names = f.names;
  const auto& shapes = f.shapes;
  const std::uint32_t count = static_cast<std::uint32_t>(names.size());
  Reader reader(path, f.bytes, f.bytes.size() - 4, f.payload_pos);
  // Match against the destinations before decoding any value.
  if (count != tensors.size()) {
    reader.Fail("file holds " + std::to_string(count) + " tensors, expected " +
                std::to_string(tensors.size()));
  }
  for (std::size_t i = 0; i < tensors.size(); ++i) {
    const Matrix& dst = *tensors[i].tensor;
    if (names[i] != tensors[i].name) {
      reader.Fail("tensor " + std::to_string(i) + " is '" + names[i] + "', expected '" +
                  tensors[i].name + "'");
    }
    if (shapes[i].first != dst.rows() || shapes[i].second != dst.cols()) {
      reader.Fail(
          "shape mismatch for '" + names[i] + "': file " +
          Shape(shapes[i].first, shapes[i].second) + ", expected " +
          Shape(static_cast<std::uint64_t>(dst.rows()), static_cast<std::uint64_t>(dst.cols())));
    }
  }
  std::vector<Matrix> staged;
  staged.reserve(tensors.size());
  for (std::size_t i = 0; i < tensors.size(); ++i) {
    Matrix m(shapes[i].first, shapes[i].second);
    for (Index j = 0; j < m.size(); ++j) m.data()[j] = reader.Float();
    staged.push_back(std::move(m));
  }
  for (std::size_t i = 0; i < tensors.size(); ++i) *tensors[i].tensor = staged[i];
}

Matrix PackWords(const std::vector<std::uint64_t>& words) {
  Matrix m(1, static_cast<Index>(4 * words.size()));
  for (std::size_t i = 0; i < words.size(); ++i) {
    for (int k = 0; k < 4; ++k) {
      m(0, static_cast<Index>(4 * i + k)) = static_cast<float>((words[i] >> (16 * k)) & 0xffffu);
    }
  }
  return m;
}

std::vector<std::uint64_t> UnpackWords(const Matrix& packed) {
  if (packed.rows() != 1 || packed.cols() % 4 != 0) {
    throw std::runtime_error("packed words: shape " +
                             Shape(static_cast<std::uint64_t>(packed.rows()),
                                   static_cast<std::uint64_t>(packed.cols())) +
                             " is not 1 x 4n");
  }
  std::vector<std::uint64_t> words(static_cast<std::size_t>(packed.cols() / 4));
  for (std::size_t i = 0; i < words.size(); ++i) {
    for (int k = 0; k < 4; ++k) {
      const float piece = packed(0, static_cast<Index>(4 * i + k));
      if (!(piece >= 0.0f && piece <= 65535.0f) || piece != std::floor(piece)) {
        throw std::runtime_error("packed words: entry " + std::to_string(4 * i + k) +
                                 " is not a 16-bit piece");
      }
      words[i] |= static_cast<std::uint64_t>(piece) << (16 * k);
    }
  }
  return words;
}

Matrix PackDoubles(const std::vector<double>& values) {
  std::vector<std::uint64_t> words(values.size());
  std::memcpy(words.data(), values.data(), sizeof(double) * values.size());
  return PackWords(words);
}

std::vector<double> UnpackDoubles(const Matrix& packed) {
  const std::vector<std::uint64_t> words = UnpackWords(packed);
  std::vector<double> values(words.size());
  std::memcpy(values.data(), words.data(), sizeof(double) * words.size());
  return values;
}

Matrix PackRng(const Rng& rng) {
  std::ostringstream out;
  out << rng;  // the standard's textual state: 312 words, then the position
  std::istringstream in(out.str());
  std::vector<std::uint64_t> words;
  std::uint64_t w = 0;
  while (in >> w) words.push_back(w);
  if (words.size() != static_cast<std::size_t>(kRngStateWords)) {
    throw std::logic_error("PackRng: unexpected mt19937_64 state of " +
                           std::to_string(words.size()) + " words");
  }
  return PackWords(words);
}

void UnpackRng(const Matrix& packed, Rng* rng) {
  const std::vector<std::uint64_t> words = UnpackWords(packed);
  if (words.size() != static_cast<std::size_t>(kRngStateWords)) {
    throw std::runtime_error("RNG state of " + std::to_string(words.size()) + " words, expected " +
                             std::to_string(kRngStateWords));
  }
  std::ostringstream text;
  for (std::uint64_t w : words) text << w << ' ';
  std::istringstream in(text.str());
  Rng restored;
  in >> restored;
  if (in.fail()) throw std::runtime_error("RNG state does not parse");
  *rng = restored;
}

}  // namespace bdrl::nn
