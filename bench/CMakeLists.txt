# Benchmarks (not tests): speed figures go to docs/BENCHMARKS.md with their commands.
add_executable(powdem-bench bench_main.cpp)
target_link_libraries(powdem-bench PRIVATE powdem_runner CLI11::CLI11 powdem_options powdem_warnings)

add_executable(powdem-packing-probe packing_probe.cpp)
target_link_libraries(powdem-packing-probe PRIVATE powdem_scene powdem_options powdem_warnings)

add_executable(powdem-numerics-study numerics_study.cpp)
target_link_libraries(powdem-numerics-study PRIVATE powdem_runner CLI11::CLI11 powdem_options powdem_warnings)

add_executable(powdem-strength-probe strength_probe.cpp)
target_link_libraries(powdem-strength-probe PRIVATE powdem_io powdem_analysis CLI11::CLI11 powdem_options powdem_warnings)

# The coordinator's cost per replica (a real broker and store, a scripted zero-cost worker).
add_executable(powdem-coordinator-bench coordinator_overhead.cpp)
target_link_libraries(powdem-coordinator-bench PRIVATE powdem_server CLI11::CLI11 Threads::Threads powdem_options
  powdem_warnings)

add_executable(powdem-fingerprint fingerprint.cpp)
target_link_libraries(powdem-fingerprint PRIVATE powdem_runner CLI11::CLI11 powdem_options powdem_warnings)

add_executable(powdem-compact-probe compact_probe.cpp)
target_link_libraries(powdem-compact-probe PRIVATE powdem_runner CLI11::CLI11 powdem_options powdem_warnings)

add_executable(powdem-core-latency core_latency.cpp)
target_link_libraries(powdem-core-latency PRIVATE CLI11::CLI11 Threads::Threads OpenMP::OpenMP_CXX powdem_options powdem_warnings)
# (the engine's wait policy, common/dem/src/threads.hpp: --waits)
target_include_directories(powdem-core-latency PRIVATE ${PROJECT_SOURCE_DIR}/common/dem/src)

# The time the host takes from each CPU, and the two-thread ceiling it leaves (issue 12).
add_executable(powdem-host-gaps host_gaps.cpp)
target_link_libraries(powdem-host-gaps PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads powdem_options
  powdem_warnings)
