# bdrl_common: plain helpers with no LCM (clock, counters, heartbeat model, signals, logging).
# bdrl_transport: the one LCM wrapper (the only code that includes lcm.h) and its message tags.
add_library(bdrl_common clock.cc counters.cc cpu_list.cc heartbeat.cc log_streams.cc run_identity.cc
            signals.cc)
target_include_directories(bdrl_common PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_common PUBLIC bdrl_lcmtypes spdlog::spdlog bdrl_git_revision
                      PRIVATE bdrl_warnings)

# bdrl::GitRevision(): the source tree's commit, looked up at every build (not only at configure
# time) so a summary.json names the code that actually ran.
set(BDRL_GIT_REVISION_CC "${CMAKE_CURRENT_BINARY_DIR}/git_revision.cc")
add_custom_target(bdrl_git_revision_file
  COMMAND "${CMAKE_COMMAND}" -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${BDRL_GIT_REVISION_CC}
          -P "${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake"
  BYPRODUCTS "${BDRL_GIT_REVISION_CC}"
  COMMENT "git revision" VERBATIM)
add_library(bdrl_git_revision STATIC "${BDRL_GIT_REVISION_CC}")
add_dependencies(bdrl_git_revision bdrl_git_revision_file)

# bdrl_config: flat YAML configs and the schema binding keys to fields, for every service.
add_library(bdrl_config config_schema.cc)
target_include_directories(bdrl_config PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_config PRIVATE yaml-cpp bdrl_warnings)

# message_tag: HMAC-SHA256 message tags with OpenSSL's libcrypto (libssl-dev).
add_library(bdrl_transport lcm_bus.cc lcm_log.cc message_tag.cc)
target_link_libraries(bdrl_transport PUBLIC bdrl_common bdrl_lcmtypes
                      PRIVATE bdrl::lcm OpenSSL::Crypto bdrl_warnings)

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/nn/CMakeLists.txt")
  add_subdirectory(nn)
endif()
