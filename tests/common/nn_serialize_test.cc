// Tensor files: bit-exact round trips, optimiser resume, and every corruption rejected with a
// clear message while the destination stays unchanged.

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
  resumed_adam.LoadedState();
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
    EXPECT_EQ(info[i].rows, static_cast<std::uint32_t>(params[i].value->rows()));
    EXPECT_EQ(info[i].cols, static_cast<std::uint32_t>(params[i].value->cols()));
  }
  std::string bytes = ReadBytes();
  bytes[bytes.size() - 9] ^= 0x10;
  WriteBytes(bytes);
  EXPECT_THROW(ReadTensorInfo(path_), std::runtime_error);
}

TEST(NnExactPacking, WordsDoublesAndRngRoundTripBitForBit) {
  const std::vector<std::uint64_t> words = {0, 1, 0xFFFFFFFFFFFFFFFFull, 0x0123456789ABCDEFull};
  EXPECT_EQ(UnpackWords(PackWords(words)), words);
  const std::vector<double> doubles = {0.1, -1e300, 5e-324, std::nan(""), 1.0 / 3.0};
  const std::vector<double> back = UnpackDoubles(PackDoubles(doubles));
  ASSERT_EQ(back.size(), doubles.size());
  EXPECT_EQ(std::memcmp(back.data(), doubles.data(), sizeof(double) * doubles.size()), 0);

  Rng rng(42);
  for (int i = 0; i < 1000; ++i) rng();  // mid-stream, not at a block boundary
  const Matrix packed = PackRng(rng);
  EXPECT_EQ(packed.cols(), 4 * kRngStateWords);
  Rng restored(7);
  UnpackRng(packed, &restored);
  for (int i = 0; i < 2000; ++i) ASSERT_EQ(restored(), rng()) << "draw " << i;

  Matrix bad = packed;
  bad(0, 3) = 0.5f;  // not a whole 16-bit piece
  EXPECT_THROW(UnpackWords(bad), std::runtime_error);
  EXPECT_THROW(UnpackRng(PackWords({1, 2, 3}), &restored), std::runtime_error);
}

}  // namespace
}  // namespace bdrl::nn
