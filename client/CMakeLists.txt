# client: powdem, the command-line client (talks only to the coordinator; `sim` runs one
# replica in-process when run_replica is available).
add_executable(powdem src/main.cpp src/connection.cpp src/commands.cpp src/pool.cpp src/keygen.cpp)
target_link_libraries(powdem PRIVATE powdem_io powdem_proto CLI11::CLI11 Threads::Threads powdem_options powdem_warnings)
if(TARGET powdem_scene AND EXISTS ${PROJECT_SOURCE_DIR}/common/io/src/replica.cpp)
  target_sources(powdem PRIVATE src/sim.cpp)
  target_compile_definitions(powdem PRIVATE POWDEM_WITH_SIM=1)
endif()
install(TARGETS powdem RUNTIME DESTINATION bin)
