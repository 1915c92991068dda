// lcmtypes/gen_lcm_layouts.py on small .lcm inputs: the grammar the project uses is walked as
// lcm-gen encodes it, and what it cannot check (a dimension without a maximum, an unknown
// type, syntax outside the subset) fails the build instead of producing a lax walker.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

namespace {

struct GenResult {
  int status;
  std::string output;
};

class GeneratorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("gen_lcm_layouts_test_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Writes `text` as <name>.lcm and runs the generator on it (plus `extra` files).
  GenResult Generate(const std::string& name, const std::string& text,
                     const std::string& extra = "") {
    std::ofstream(dir_ / (name + ".lcm")) << text;
    const std::string out = (dir_ / "out.hpp").string();
    const std::string command = "python3 " BDRL_SOURCE_DIR "/lcmtypes/gen_lcm_layouts.py " + out +
                                " " + (dir_ / (name + ".lcm")).string() + " " + extra + " 2>&1";
    GenResult run{-1, ""};
    std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
    if (!pipe) return run;
    std::array<char, 512> buffer{};
    while (fgets(buffer.data(), static_cast<int>(buffer.size()), pipe.get()) != nullptr) {
      run.output += buffer.data();
    }
    run.status = pclose(pipe.release());
    if (run.status == 0) {
      std::ifstream in(out);
      run.output.assign(std::istreambuf_iterator<char>(in), {});
    }
    return run;
  }

  std::filesystem::path dir_;
};

TEST_F(GeneratorTest, WalksMultiDimensionalNestedAndStringArrays) {
  std::ofstream(dir_ / "inner_t.lcm") << "package t;\nstruct inner_t { int16_t a; string s; }\n";
  const GenResult run = Generate("outer_t",
                                 "package t;\n"
                                 "/* block\n comment */\n"
                                 "struct outer_t {\n"
                                 "  int64_t utime;  // line comment\n"
                                 "  int8_t rows;\n"
                                 "  int32_t cols;\n"
                                 "  const int32_t MAX_ROWS = 8, MAX_COLS = 16;\n"
                                 "  const double SCALE = 0.5;\n"
                                 "  float m[rows][cols];\n"
                                 "  double fixed[2][3];\n"
                                 "  string names[rows];\n"
                                 "  t.inner_t one;\n"
                                 "  inner_t many[cols][2];\n"
                                 "  boolean ok;\n"
                                 "}\n",
                                 (dir_ / "inner_t.lcm").string());
  ASSERT_EQ(run.status, 0) << run.output;
  const std::string& out = run.output;
  EXPECT_NE(out.find("in.Count(\"outer_t.rows\", 1, t::outer_t::MAX_ROWS, &n_rows)"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("{n_rows, n_cols}"), std::string::npos);
  EXPECT_NE(out.find("in.Array(\"outer_t.m\", 4, dims, 2)"), std::string::npos);
  EXPECT_NE(out.find("in.Skip(\"outer_t.fixed\", 48)"), std::string::npos);  // 2 x 3 doubles
  EXPECT_NE(out.find("in.String(\"outer_t.names\")"), std::string::npos);
  EXPECT_NE(out.find("LcmLayout<t::inner_t>::Walk(in)"), std::string::npos);
  EXPECT_NE(out.find("{n_cols, 2}"), std::string::npos);
  EXPECT_NE(out.find("in.Elements(\"outer_t.many\", 7, dims, 2, &count)"), std::string::npos);
  // The nested type's walker comes first.
  EXPECT_LT(out.find("struct LcmLayout<t::inner_t>"), out.find("struct LcmLayout<t::outer_t>"));
}

TEST_F(GeneratorTest, RejectsWhatItCannotCheck) {
  const struct {
    const char* text;
    const char* error;
  } cases[] = {
      {"package t; struct a_t { int32_t n; float x[n]; }", "has no maximum"},
      {"package t; struct a_t { int32_t n; const int32_t MAX_N = -1; float x[n]; }",
       "non-negative"},
      {"package t; struct a_t { float x[n]; int32_t n; const int32_t MAX_N = 4; }",
       "not an earlier member"},
      {"package t; struct a_t { double n; const int32_t MAX_N = 4; float x[n]; }",
       "not a scalar integer"},
      {"package t; struct a_t { other_t x; }", "unknown type"},
      {"package t; struct a_t { int32_t a, b; }", "several members"},
      {"package t; enum a_t { A = 1; }", "unsupported top-level"},
      {"package t; struct a_t { a_t self; }", "recursive"},
  };
  for (const auto& c : cases) {
    const GenResult run = Generate("a_t", c.text);
    EXPECT_NE(run.status, 0) << c.text;
    EXPECT_NE(run.output.find(c.error), std::string::npos) << c.text << "\n" << run.output;
  }
}

}  // namespace
