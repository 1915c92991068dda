# The learning core without LCM (replay, HER, normalisers, algorithms) and the bdrl-agent shell.
file(GLOB BDRL_AGENT_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
list(FILTER BDRL_AGENT_SOURCES EXCLUDE REGEX ".*_main\\.cc$")
add_library(bdrl_agent ${BDRL_AGENT_SOURCES})
target_include_directories(bdrl_agent PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_agent PUBLIC bdrl_common PRIVATE bdrl_warnings)
if(TARGET bdrl_nn)
  target_link_libraries(bdrl_agent PUBLIC bdrl_nn)
endif()
