// bdrl-review: the videos of a run at a glance. Prints videos/index.csv as a table (sorted,
// filtered, limited), and optionally writes a contact sheet (first, middle and last frame of
// each chosen video) and a reel (the chosen videos in one MP4), and opens them when a display
// and a viewer exist. A thin shell over the review library.
//   bdrl-review runs/<run> [--sort failures] [--filter kind=eval] [--limit 10]
//               [--contact-sheet sheet.png] [--reel reel.mp4] [--open]
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "review/contact_sheet.h"
#include "review/reel.h"
#include "review/video_review.h"
#include "review/viewer.h"

namespace {

namespace fs = std::filesystem;
using namespace bdrl::review;

// An output must not replace one of the run's videos or its index.
void CheckOutput(const std::string& out, const VideoIndexTable& table) {
  std::error_code ec;
  const fs::path target = fs::weakly_canonical(out, ec);
  for (const VideoIndexRow& row : table.rows) {
    if (target == fs::weakly_canonical(table.videos_dir / row.file, ec)) {
      throw std::invalid_argument(out + " is one of the run's videos");
    }
  }
  if (target == fs::weakly_canonical(table.csv, ec)) {
    throw std::invalid_argument(out + " is the run's index");
  }
}

void Show(const std::string& path, bool open, const std::string& what) {
  const std::string full = fs::absolute(path).lexically_normal().string();
  if (open) {
    const std::vector<std::string> command = ViewerCommand(full, ViewerEnvironment::FromProcess());
    if (!command.empty()) {
      StartDetached(command);
      std::cout << what << ": " << full << " (opened with " << command[0] << ")\n";
      return;
    }
    std::cout << what << ": " << full << " (not opened: no display or no viewer)\n";
    return;
  }
  std::cout << what << ": " << full << '\n';
}

int Run(const std::string& run, const Selection& selection, const std::string& sheet_path,
        const ContactSheetOptions& sheet_options, const std::string& reel_path, bool open) {
  const VideoIndexTable table = LoadVideoIndex(run);
  for (const std::string& w : table.warnings) std::cerr << "bdrl-review: " << w << '\n';
  const std::vector<VideoIndexRow> chosen = SelectRows(table.rows, selection);
  std::cout << table.csv.string() << ": " << table.rows.size() << " videos, " << chosen.size()
            << " shown\n";
  std::cout << FormatTable(chosen);
  if ((!sheet_path.empty() || !reel_path.empty()) && chosen.empty()) {
    std::cerr << "bdrl-review: no video chosen, nothing to write\n";
    return 1;
  }
  if (!sheet_path.empty()) {
    CheckOutput(sheet_path, table);
    const ContactSheet sheet = MakeContactSheet(chosen, table.videos_dir, sheet_options);
    for (const std::string& w : sheet.warnings) std::cerr << "bdrl-review: " << w << '\n';
    WritePng(sheet_path, sheet.image);
    Show(sheet_path, open,
         "contact sheet (" + std::to_string(chosen.size()) + " videos, " +
             std::to_string(sheet.image.width) + "x" + std::to_string(sheet.image.height) + ")");
  }
  if (!reel_path.empty()) {
    CheckOutput(reel_path, table);
    const Reel reel = WriteReel(chosen, table.videos_dir, reel_path);
    for (const std::string& w : reel.warnings) std::cerr << "bdrl-review: " << w << '\n';
    Show(reel_path, open,
         "reel (" + std::to_string(chosen.size()) + " videos, " + std::to_string(reel.frames) +
             " frames, " + reel.codec + ")");
  }
  if (open && sheet_path.empty() && reel_path.empty()) {
    std::cout << "(--open: nothing written to open; add --contact-sheet or --reel)\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bdrl-review: a run's videos as a table, a contact sheet and a reel"};
  std::string run, sort = "file", sheet_path, reel_path;
  std::vector<std::string> filters;
  Selection selection;
  ContactSheetOptions sheet_options;
  bool open = false;
  app.add_option("run", run, "run folder (runs/<run>) or its videos/ folder")->required();
  app.add_option("--sort", sort,
                 "file (index order), failures (failures first, then lowest return), "
                 "uncertainty|u_model, u_aleatoric, u_reward (highest mean first), last-eval "
                 "(the last evaluation's episodes first)");
  app.add_option("--filter", filters, "kind=train|eval, success=0|1 (repeatable: all must hold)");
  app.add_option("--limit", selection.limit, "show at most N videos (0: all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--contact-sheet", sheet_path,
                 "write a PNG: first, middle and last frame of each chosen video");
  app.add_option("--thumb-width", sheet_options.thumb_width, "contact sheet frame width, pixels")
      ->check(CLI::Range(8, 4096));
  app.add_option("--reel", reel_path, "write an MP4 of the chosen videos one after another");
  app.add_flag("--open", open, "open what was written when a display and a viewer exist");
  CLI11_PARSE(app, argc, argv);
  try {
    selection.sort = ParseSortKey(sort);
    for (const std::string& f : filters) AddFilter(f, &selection);
  } catch (const std::invalid_argument& e) {
    std::cerr << "bdrl-review: " << e.what() << '\n';
    return 2;
  }
  try {
    return Run(run, selection, sheet_path, sheet_options, reel_path, open);
  } catch (const std::exception& e) {
    std::cerr << "bdrl-review: " << e.what() << '\n';
    return 1;
  }
}
