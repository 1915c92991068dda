# bdrl_render: off-screen rendering (OSMesa + MuJoCo mjr_*), MP4 encoding (FFmpeg), the episode
# collector and the render worker, no LCM; bdrl_render_endpoint: its LCM side; bdrl-render: the
# SIM_STATE -> MP4 service, a thin executable. libOSMesa is linked directly so that its
# OSMesaGetProcAddress is a global symbol for MuJoCo's GL loader (episode_renderer.h).
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswscale)
add_library(bdrl_render episode_renderer.cc video_writer.cc episode_collector.cc render_worker.cc
            video_index.cc)
target_include_directories(bdrl_render PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_render PUBLIC bdrl_sim_env bdrl_lcmtypes bdrl_common Threads::Threads
                      PRIVATE PkgConfig::OSMESA PkgConfig::FFMPEG ${CMAKE_DL_LIBS} bdrl_warnings)

add_library(bdrl_render_endpoint render_endpoint.cc)
target_link_libraries(bdrl_render_endpoint PUBLIC bdrl_render bdrl_sim_protocol bdrl_transport
                      PRIVATE bdrl_warnings)

# bdrl_render_replay: the videos a run's renderer did not finish, made again from its LCM log
# (no LCM library: the log is read as bytes).
add_library(bdrl_render_replay log_replay.cc)
target_link_libraries(bdrl_render_replay PUBLIC bdrl_render
                      PRIVATE bdrl_logger bdrl_sim_protocol bdrl_transport bdrl_warnings)

# The render.* keys of a run's config.yaml, for bdrl-agent (which writes them) and bdrl-launch
# (which passes them to bdrl-render); no rendering code.
add_library(bdrl_render_options render_options.cc)
target_include_directories(bdrl_render_options PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_render_options PUBLIC bdrl_config PRIVATE bdrl_warnings)

add_executable(bdrl-render render_main.cc)
target_link_libraries(bdrl-render PRIVATE bdrl_render_endpoint bdrl_render_replay CLI11::CLI11
                      bdrl_warnings)
