# common/daemon: the start-up both daemons share (powdemd, powdem-worker): common options,
# log level, stop signals, CURVE key files, the checkpoint size limit. No engine, no database.
add_library(powdem_daemon STATIC src/daemon.cpp)
target_include_directories(powdem_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powdem_daemon
  PUBLIC CLI11::CLI11 powdem_proto powdem_options
  PRIVATE spdlog::spdlog powdem_io powdem_warnings)
