// Tensor files: bit-exact round trips of every dtype, optimiser resume, and every corruption,
// dtype mismatch or older format rejected with a clear message while the destination stays
// unchanged.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "common/nn/init.h"
#include "common/nn/mlp.h"
#include "common/nn/optim.h"
#include "common/nn/serialize.h"

namespace bdrl::nn {
namespace {

namespace fs = std::filesystem;

class NnSerializeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / ("nn_serialize_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    path_ = (dir_ / "net.bdrlnn").string();
    Rng rng(1);
    InitPyTorchDefault(net_, rng);
    SaveTensors(path_, ValuesOf(net_.parameters()));
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string ReadBytes() const {
    std::ifstream in(path_, std::ios::binary | std::ios::ate);
    std::string bytes(static_cast<std::size_t>(in.tellg()), '\0');
    in.seekg(0);
    in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return bytes;
  }
  void WriteBytes(const std::string& bytes) const {
    std::ofstream(path_, std::ios::binary | std::ios::trunc) << bytes;
  }
  // Loads into a freshly initialised network; expects a throw mentioning `message` and that the
  // network keeps every value it had.
  void ExpectRejected(const std::string& message, MlpConfig config = {{5, 8, 3}}) const {
    Mlp dst(std::move(config));
    Rng rng(2);
    InitPyTorchDefault(dst, rng);
    std::vector<Matrix> before;
    for (const Parameter& p : dst.parameters()) before.push_back(*p.value);
    try {
      LoadTensors(path_, ValuesOf(dst.parameters()));
      ADD_FAILURE() << "no exception, expected '" << message << "'";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path_), std::string::npos) << e.what();
    }
    const std::vector<Parameter> after = dst.parameters();
    for (std::size_t i = 0; i < before.size(); ++i) EXPECT_EQ(*after[i].value, before[i]);
  }

  fs::path dir_;
  std::string path_;
  Mlp net_{{{5, 8, 3}}};
};

TEST_F(NnSerializeTest, RoundTripIsBitExact) {
  net_.layer(0).bias()(0, 0) = -0.0f;
  net_.layer(0).bias()(0, 1) = std::numeric_limits<float>::denorm_min();
  net_.layer(0).bias()(0, 2) = std::numeric_limits<float>::infinity();
  net_.layer(0).bias()(0, 3) = std::numeric_limits<float>::quiet_NaN();
  SaveTensors(path_, ValuesOf(net_.parameters()));
  Mlp copy({{5, 8, 3}});
  LoadTensors(path_, ValuesOf(copy.parameters()));
  const std::vector<Parameter> a = net_.parameters(), b = copy.parameters();
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].value->size(), b[i].value->size());
    EXPECT_EQ(std::memcmp(a[i].value->data(), b[i].value->data(),
                          sizeof(float) * static_cast<std::size_t>(a[i].value->size())),
              0)
        << a[i].name;
  }
  // The atomic write leaves no temporary file behind.
  int files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 1);
}

TEST_F(NnSerializeTest, TruncatedFileIsRejected) {
  const std::string bytes = ReadBytes();
  for (std::size_t keep : {std::size_t{0}, std::size_t{5}, std::size_t{14}, std::size_t{40},
                           bytes.size() / 2, bytes.size() - 4, bytes.size() - 1}) {
    WriteBytes(bytes.substr(0, keep));
    SCOPED_TRACE("kept " + std::to_string(keep) + " bytes");
    ExpectRejected("truncated");
  }
}

TEST_F(NnSerializeTest, FlippedPayloadByteFailsChecksum) {
  std::string bytes = ReadBytes();
  bytes[bytes.size() - 20] = static_cast<char>(bytes[bytes.size() - 20] ^ 0x10);
  WriteBytes(bytes);
  ExpectRejected("checksum mismatch");
}

TEST_F(NnSerializeTest, WrongMagicIsRejected) {
  std::string bytes = ReadBytes();
  bytes[0] = 'X';
  WriteBytes(bytes);
  ExpectRejected("bad magic");
}

TEST_F(NnSerializeTest, ShapeMismatchIsRejected) {
  ExpectRejected("shape mismatch for 'layer0.weight': file 5x8, expected 5x9", {{5, 9, 3}});
}

TEST_F(NnSerializeTest, TensorCountMismatchIsRejected) {
  ExpectRejected("file holds 4 tensors, expected 6", {{5, 8, 8, 3}});
}

TEST_F(NnSerializeTest, MissingFileIsRejected) {
  fs::remove(path_);
  ExpectRejected("cannot open");
}

TEST_F(NnSerializeTest, SaveReplacesAnExistingFile) {
  Rng rng(9);
  InitPyTorchDefault(net_, rng);
  SaveTensors(path_, ValuesOf(net_.parameters()));
  Mlp copy({{5, 8, 3}});
  LoadTensors(path_, ValuesOf(copy.parameters()));
  EXPECT_EQ(copy.layer(1).weight(), net_.layer(1).weight());
}

TEST_F(NnSerializeTest, UnwritableDirectoryThrows) {
  EXPECT_THROW(SaveTensors((dir_ / "missing" / "x").string(), ValuesOf(net_.parameters())),
               std::runtime_error);
}

// Training, saving network + Adam state, and resuming gives the same weights as never stopping.
TEST_F(NnSerializeTest, AdamResumeIsBitIdentical) {
  const Matrix x = Matrix::Ones(4, 5);
  const Matrix d_out = Matrix::Constant(4, 3, 0.1f);
  auto train = [&](Mlp& net, Adam& adam, int steps) {
    for (int i = 0; i < steps; ++i) {
      net.Forward(x);
      net.Backward(d_out);
      adam.Step();
    }
  };
  Adam adam(net_.parameters(), {1e-2f});
  train(net_, adam, 3);
  std::vector<NamedTensor> all = ValuesOf(net_.parameters());
  for (const NamedTensor& t : adam.state()) all.push_back(t);
  SaveTensors(path_, all);
  train(net_, adam, 2);

  Mlp resumed({{5, 8, 3}});
  Adam resumed_adam(resumed.parameters(), {1e-2f});
  std::vector<NamedTensor> dst = ValuesOf(resumed.parameters());
  for (const NamedTensor& t : resumed_adam.state()) dst.push_back(t);
  LoadTensors(path_, dst);
  EXPECT_EQ(resumed_adam.step_count(), 3);
  train(resumed, resumed_adam, 2);
  for (int l = 0; l < net_.num_layers(); ++l) {
    EXPECT_EQ(resumed.layer(l).weight(), net_.layer(l).weight());
    EXPECT_EQ(resumed.layer(l).bias(), net_.layer(l).bias());
  }
}

TEST(NnCrc32Test, KnownValue) {
  EXPECT_EQ(Crc32("123456789", 9), 0xCBF43926u);  // the standard CRC-32 check value
}

TEST_F(NnSerializeTest, ReadTensorInfoListsNamesAndShapesAndRejectsCorruption) {
  const std::vector<TensorInfo> info = ReadTensorInfo(path_);
  const std::vector<Parameter> params = net_.parameters();
  ASSERT_EQ(info.size(), params.size());
  for (std::size_t i = 0; i < info.size(); ++i) {
    EXPECT_EQ(info[i].name, params[i].name);
    EXPECT_EQ(info[i].dtype, DType::kFloat32);
    EXPECT_EQ(info[i].shape,
              (std::vector<std::uint32_t>{static_cast<std::uint32_t>(params[i].value->rows()),
                                          static_cast<std::uint32_t>(params[i].value->cols())}));
  }
  std::string bytes = ReadBytes();
  bytes[bytes.size() - 9] ^= 0x10;
  WriteBytes(bytes);
  EXPECT_THROW(ReadTensorInfo(path_), std::runtime_error);
}

TEST(NnExactPacking, DoublesAndRngRoundTripBitForBit) {
  const std::vector<double> doubles = {0.1, -1e300, 5e-324, std::nan(""), 1.0 / 3.0};
  const std::vector<double> back = DoublesFromBits(DoubleBits(doubles));
  ASSERT_EQ(back.size(), doubles.size());
  EXPECT_EQ(std::memcmp(back.data(), doubles.data(), sizeof(double) * doubles.size()), 0);

  Rng rng(42);
  for (int i = 0; i < 1000; ++i) rng();  // mid-stream, not at a block boundary
  const std::vector<std::uint64_t> state = RngState(rng);
  EXPECT_EQ(state.size(), kRngStateWords);
  Rng restored(7);
  SetRngState(state, &restored);
  for (int i = 0; i < 2000; ++i) ASSERT_EQ(restored(), rng()) << "draw " << i;
  EXPECT_THROW(SetRngState({1, 2, 3}, &restored), std::runtime_error);
}

// A file of one entry of each dtype: float32 matrix, int64 scalar and array, uint64 array.
class NnTypedEntriesTest : public NnSerializeTest {
 protected:
  void SetUp() override {
    NnSerializeTest::SetUp();
    matrix_ << 1.5f, -0.0f, std::numeric_limits<float>::quiet_NaN(), 3.0f, -2.0f, 1e-40f;
    SaveTensors(path_, Entries(&matrix_, &counter_, &signed_, &words_));
  }
  static std::vector<NamedTensor> Entries(Matrix* m, std::int64_t* counter,
                                          std::vector<std::int64_t>* s,
                                          std::vector<std::uint64_t>* w) {
    return {{"matrix", m},
            NamedTensor::Int64("counter", counter),
            NamedTensor::Int64("signed", s),
            NamedTensor::Uint64("words", w)};
  }
  // Expects `load` to throw a std::runtime_error whose message contains `message`.
  template <typename F>
  static void ExpectThrowContaining(F load, const std::string& message) {
    try {
      load();
      ADD_FAILURE() << "no exception, expected '" << message << "'";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }

  Matrix matrix_{2, 3};
  std::int64_t counter_ = (std::int64_t{1} << 40) + 3;  // beyond float32's whole numbers
  std::vector<std::int64_t> signed_ = {std::numeric_limits<std::int64_t>::min(), -1, 0,
                                       std::numeric_limits<std::int64_t>::max()};
  std::vector<std::uint64_t> words_ = {0, 1, 0xFFFFFFFFFFFFFFFFull, 0x0123456789ABCDEFull};
};

TEST_F(NnTypedEntriesTest, EveryDtypeRoundTripsBitForBit) {
  Matrix m = Matrix::Zero(2, 3);
  std::int64_t counter = 0;
  std::vector<std::int64_t> s(4);
  std::vector<std::uint64_t> w(4);
  LoadTensors(path_, Entries(&m, &counter, &s, &w));
  EXPECT_EQ(std::memcmp(m.data(), matrix_.data(), sizeof(float) * 6), 0);
  EXPECT_EQ(counter, counter_);
  EXPECT_EQ(s, signed_);
  EXPECT_EQ(w, words_);

  const std::vector<TensorInfo> info = ReadTensorInfo(path_);
  ASSERT_EQ(info.size(), 4u);
  EXPECT_EQ(info[0].dtype, DType::kFloat32);
  EXPECT_EQ(info[0].shape, (std::vector<std::uint32_t>{2, 3}));
  EXPECT_EQ(info[1].dtype, DType::kInt64);
  EXPECT_EQ(info[1].shape, std::vector<std::uint32_t>{1});
  EXPECT_EQ(info[2].dtype, DType::kInt64);
  EXPECT_EQ(info[2].size(), 4u);
  EXPECT_EQ(info[3].dtype, DType::kUint64);
  EXPECT_EQ(&RequireTensor(path_, info, "words", DType::kUint64), &info[3]);
  EXPECT_EQ(FindTensor(info, "absent"), nullptr);
}

TEST_F(NnTypedEntriesTest, WrongDtypeIsAClearError) {
  Matrix m = Matrix::Zero(2, 3), counter_as_float = Matrix::Zero(1, 1);
  std::vector<std::int64_t> s(4);
  std::vector<std::uint64_t> w(4);
  std::int64_t counter = 7;
  const std::vector<NamedTensor> as_float = {{"matrix", &m},
                                             {"counter", &counter_as_float},
                                             NamedTensor::Int64("signed", &s),
                                             NamedTensor::Uint64("words", &w)};
  ExpectThrowContaining([&] { LoadTensors(path_, as_float); },
                        path_ + ": dtype mismatch for 'counter': file int64, expected float32");
  EXPECT_EQ(m, Matrix::Zero(2, 3));  // nothing loaded
  std::vector<NamedTensor> as_signed = Entries(&m, &counter, &s, &w);
  as_signed[3] = NamedTensor::Int64("words", &s);
  ExpectThrowContaining([&] { LoadTensors(path_, as_signed); },
                        "dtype mismatch for 'words': file uint64, expected int64");
  EXPECT_EQ(counter, 7);

  const std::vector<TensorInfo> info = ReadTensorInfo(path_);
  ExpectThrowContaining([&] { RequireTensor(path_, info, "words", DType::kInt64); },
                        path_ + ": entry 'words' is uint64, expected int64");
  ExpectThrowContaining([&] { RequireTensor(path_, info, "absent", DType::kInt64); },
                        path_ + ": no entry 'absent'");
}

TEST_F(NnTypedEntriesTest, IntegerShapeMismatchIsRejected) {
  Matrix m(2, 3);
  std::int64_t counter = 0;
  std::vector<std::int64_t> s(3);
  std::vector<std::uint64_t> w(4);
  ExpectThrowContaining([&] { LoadTensors(path_, Entries(&m, &counter, &s, &w)); },
                        "shape mismatch for 'signed': file [4], expected [3]");
  EXPECT_EQ(counter, 0);
}

TEST_F(NnTypedEntriesTest, TruncatedOrCorruptFileIsRejected) {
  const std::string bytes = ReadBytes();
  for (std::size_t keep :
       {std::size_t{10}, std::size_t{30}, bytes.size() - 12, bytes.size() - 4, bytes.size() - 1}) {
    WriteBytes(bytes.substr(0, keep));
    ExpectThrowContaining([&] { ReadTensorInfo(path_); }, "truncated");
  }
  // An unknown dtype code under a valid checksum: rejected by name, not as a checksum error.
  std::string bad = bytes.substr(0, bytes.size() - 4);
  const std::size_t dtype_pos = 16 + 4 + std::string("matrix").size();  // after the name
  ASSERT_EQ(bad[dtype_pos], static_cast<char>(DType::kFloat32));
  bad[dtype_pos] = 9;
  const std::uint32_t crc = Crc32(bad.data(), bad.size());
  for (int i = 0; i < 4; ++i) bad.push_back(static_cast<char>((crc >> (8 * i)) & 0xffu));
  WriteBytes(bad);
  ExpectThrowContaining([&] { ReadTensorInfo(path_); }, "unknown dtype 9");
  // A flipped payload byte of the uint64 entry.
  std::string flipped = bytes;
  flipped[bytes.size() - 10] = static_cast<char>(flipped[bytes.size() - 10] ^ 0x01);
  WriteBytes(flipped);
  ExpectThrowContaining([&] { ReadTensorInfo(path_); }, "checksum mismatch");
}

TEST_F(NnSerializeTest, OlderFormatNamesBothVersions) {
  // A complete file of format v1 (float32 only): magic, version, no tensors, checksum.
  std::string bytes = "BDRLNN01";
  for (std::uint32_t v : {1u, 0u}) {
    for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
  }
  const std::uint32_t crc = Crc32(bytes.data(), bytes.size());
  for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<char>((crc >> (8 * i)) & 0xffu));
  WriteBytes(bytes);
  ExpectRejected("checkpoint format v1; this build reads v2");
}

}  // namespace
}  // namespace bdrl::nn
