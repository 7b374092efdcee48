# worker: powdem-worker, runs replicas (never opens the database).
add_executable(powdem-worker src/main.cpp src/worker.cpp src/limits.cpp)
target_link_libraries(powdem-worker PRIVATE powdem_runner powdem_proto powdem_daemon CLI11::CLI11 spdlog::spdlog
  Threads::Threads powdem_options powdem_warnings)
install(TARGETS powdem-worker RUNTIME DESTINATION bin)
