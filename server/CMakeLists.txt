# server: powdemd, the coordinator. It never runs the engine: it links the engine-free
# powdem_io (spec and result validation), never powdem_runner, the scenes or OpenMP.
add_library(powdem_server STATIC src/sqlite.cpp src/store.cpp src/broker.cpp src/requests.cpp
  src/coordinator_lock.cpp)
target_include_directories(powdem_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(powdem_server
  PUBLIC powdem_proto powdem_io powdem_analysis SQLite::SQLite3 spdlog::spdlog powdem_options
  PRIVATE powdem_warnings)
add_executable(powdemd src/main.cpp)
target_link_libraries(powdemd PRIVATE powdem_server powdem_daemon CLI11::CLI11 Threads::Threads powdem_options
  powdem_warnings)
install(TARGETS powdemd RUNTIME DESTINATION bin)
