// --open's choice of viewer: none without a display, else the first known program on $PATH
// (pictures and videos have their own lists); a started viewer runs detached.
#include "review/viewer.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

namespace bdrl::review {
namespace {

namespace fs = std::filesystem;

class ViewerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("bdrl_viewer_test_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "bin");
  }
  void TearDown() override { fs::remove_all(dir_); }

  void Program(const std::string& name, bool executable = true) {
    const fs::path p = dir_ / "bin" / name;
    std::ofstream(p) << "#!/bin/sh\n";
    ::chmod(p.c_str(), executable ? 0755 : 0644);
  }
  ViewerEnvironment Env(const std::string& display, const std::string& wayland = "") const {
    return {display, wayland, "/nonexistent:" + (dir_ / "bin").string()};
  }

  fs::path dir_;
};

TEST_F(ViewerTest, NoDisplayMeansNoViewer) {
  Program("xdg-open");
  EXPECT_TRUE(ViewerCommand("/tmp/sheet.png", Env("")).empty());
  EXPECT_EQ(ViewerCommand("/tmp/sheet.png", Env(":0")),
            (std::vector<std::string>{"xdg-open", "/tmp/sheet.png"}));
  EXPECT_EQ(ViewerCommand("/tmp/sheet.png", Env("", "wayland-0")).size(), 2u);
}

TEST_F(ViewerTest, PicturesAndVideosHaveTheirOwnPrograms) {
  EXPECT_TRUE(ViewerCommand("/tmp/reel.mp4", Env(":0")).empty());
  Program("feh");
  Program("mpv", false);  // not executable: not a candidate
  EXPECT_EQ(ViewerCommand("/tmp/sheet.png", Env(":0"))[0], "feh");
  EXPECT_TRUE(ViewerCommand("/tmp/reel.mp4", Env(":0")).empty());
  Program("ffplay");
  EXPECT_EQ(ViewerCommand("/tmp/reel.mp4", Env(":0"))[0], "ffplay");
  EXPECT_EQ(ViewerCommand("/tmp/sheet.png", Env(":0"))[0], "feh");
  Program("xdg-open");
  EXPECT_EQ(ViewerCommand("/tmp/reel.mp4", Env(":0"))[0], "xdg-open");
}

TEST_F(ViewerTest, StartsTheViewerDetached) {
  const fs::path marker = dir_ / "opened";
  // Written under another name and renamed, so the file appears whole.
  StartDetached({"/bin/sh", "-c",
                 "echo ok > '" + marker.string() + ".tmp' && mv '" + marker.string() + ".tmp' '" +
                     marker.string() + "'"});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!fs::exists(marker)) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "the command never ran";
    std::this_thread::yield();
  }
  EXPECT_THROW(StartDetached({(dir_ / "no-such-viewer").string()}), std::runtime_error);
}

}  // namespace
}  // namespace bdrl::review
