# Service tests: real processes (powdemd, powdem-worker, powdem) on loopback.
set(POWDEM_WORKER_PATH "$<TARGET_FILE:powdem-worker>")
configure_file(paths.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/paths.hpp.gen @ONLY)
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/include/service_paths.hpp
  INPUT ${CMAKE_CURRENT_BINARY_DIR}/paths.hpp.gen)

add_library(powdem_service_harness STATIC harness.cpp)
target_include_directories(powdem_service_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(powdem_service_harness PUBLIC powdem_proto SQLite::SQLite3 GTest::gtest powdem_options
  PRIVATE powdem_warnings)
add_dependencies(powdem_service_harness powdemd powdem powdem-worker)

add_executable(test_service_protocol test_protocol.cpp test_client.cpp test_broker_clock.cpp test_store.cpp
  test_single_coordinator.cpp test_adaptive.cpp)
target_link_libraries(test_service_protocol PRIVATE powdem_service_harness powdem_server GTest::gtest_main Threads::Threads
  powdem_options powdem_warnings)
gtest_discover_tests(test_service_protocol PROPERTIES LABELS service TIMEOUT 120)

add_executable(test_service_e2e test_e2e.cpp)
target_link_libraries(test_service_e2e PRIVATE powdem_service_harness GTest::gtest_main Threads::Threads
  powdem_options powdem_warnings)
gtest_discover_tests(test_service_e2e PROPERTIES LABELS service TIMEOUT 300 DISCOVERY_TIMEOUT 30)

# powdem report / study / --db: a real tiny study on the local pool, read back from the file.
add_executable(test_service_report test_report.cpp)
target_link_libraries(test_service_report PRIVATE powdem_service_harness GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_service_report PROPERTIES LABELS service TIMEOUT 300 DISCOVERY_TIMEOUT 30)

# A compact job end to end through powdemd and a worker (docs/TEST_TYPES.md).
add_executable(test_service_compact test_compact_service.cpp)
target_link_libraries(test_service_compact PRIVATE powdem_service_harness GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_service_compact PROPERTIES LABELS service TIMEOUT 300 DISCOVERY_TIMEOUT 30)

# Studies on a coordinator: study submit / status / list through powdemd and real workers.
add_executable(test_service_study test_study_service.cpp)
target_link_libraries(test_service_study PRIVATE powdem_service_harness GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_service_study PROPERTIES LABELS service TIMEOUT 300 DISCOVERY_TIMEOUT 30)

# Issue 10: budgets at submit and in the worker, sample files, the wire fuzzed against
# running processes, a coordinator stalled by SIGSTOP, a foreign database.
add_executable(test_service_hardening test_budgets.cpp test_hostile.cpp)
target_link_libraries(test_service_hardening PRIVATE powdem_service_harness powdem_server GTest::gtest_main Threads::Threads
  powdem_options powdem_warnings)
gtest_discover_tests(test_service_hardening PROPERTIES LABELS service TIMEOUT 180 DISCOVERY_TIMEOUT 30)

# Checkpoints through the service: a worker killed mid-replica, the next one resumes it from
# the coordinator's copy to the uninterrupted curve; leases, corrupt checkpoints, the field.
add_executable(test_service_checkpoint test_checkpoint_service.cpp)
target_link_libraries(test_service_checkpoint PRIVATE powdem_service_harness powdem_io GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_service_checkpoint PROPERTIES LABELS service TIMEOUT 180 DISCOVERY_TIMEOUT 30)
