# bdrl_review: a run's videos reviewed after the fact: videos/index.csv read and checked, sorted
# and filtered, the videos decoded (FFmpeg), contact sheets (PNG through zlib) and reels (the
# render service's VideoWriter); no LCM. bdrl-review: its command, a thin shell.
find_package(ZLIB REQUIRED)
pkg_check_modules(REVIEW_FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswscale)
add_library(bdrl_review video_review.cc video_reader.cc image.cc contact_sheet.cc reel.cc
            viewer.cc)
target_include_directories(bdrl_review PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_review PUBLIC bdrl_render
                      PRIVATE PkgConfig::REVIEW_FFMPEG ZLIB::ZLIB bdrl_warnings)

add_executable(bdrl-review review_main.cc)
target_link_libraries(bdrl-review PRIVATE bdrl_review CLI11::CLI11 bdrl_warnings)
