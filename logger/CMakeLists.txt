# bdrl_logger: the event-log writer/reader, CSV metrics, the record ledger and audit, and the
# recorder (no LCM library).
# bdrl_dashboard: the dashboard model, its text layout and the log source (no LCM, no ncurses).
# bdrl_dashboard_run: the dashboard on the terminal over a log or live LCM traffic; ncurses is
# confined to curses_screen.cc. The executables are thin shells.
add_library(bdrl_logger event_log.cc csv_writer.cc run_filter.cc record_ledger.cc log_recorder.cc)
target_include_directories(bdrl_logger PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_logger PUBLIC bdrl_common bdrl_lcmtypes
                      PRIVATE nlohmann_json::nlohmann_json bdrl_warnings)

add_library(bdrl_dashboard dashboard_model.cc dashboard_layout.cc dashboard_source.cc)
target_link_libraries(bdrl_dashboard PUBLIC bdrl_logger PRIVATE bdrl_warnings)

set(CURSES_NEED_NCURSES TRUE)
find_package(Curses REQUIRED)
add_library(bdrl_dashboard_run dashboard_run.cc curses_screen.cc)
target_include_directories(bdrl_dashboard_run SYSTEM PRIVATE ${CURSES_INCLUDE_DIRS})
target_link_libraries(bdrl_dashboard_run PUBLIC bdrl_dashboard
                      PRIVATE bdrl_transport ${CURSES_LIBRARIES} bdrl_warnings)

add_executable(bdrl-logger logger_main.cc)
target_link_libraries(bdrl-logger PRIVATE bdrl_logger bdrl_transport CLI11::CLI11 bdrl_warnings)

add_executable(bdrl-dashboard dashboard_main.cc)
target_link_libraries(bdrl-dashboard PRIVATE bdrl_dashboard_run CLI11::CLI11 bdrl_warnings)
