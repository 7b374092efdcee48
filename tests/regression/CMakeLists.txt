# Regression tier: small golden scenes (packing, samples, crushing) with explicit
# tolerances (docs/SAMPLES.md, docs/CRUSHING.md). Every test shares one 4000-particle
# packing cached under the build tree. Budget: the whole tier under ~6 minutes on one core.
add_executable(powdem_regression_tests
  regression_fixture.cpp
  test_packing.cpp
  test_samples.cpp
  test_crush_behaviour.cpp
  test_crush_hard_cases.cpp
  test_crush_runner.cpp
  test_rumpf.cpp
  test_compact.cpp
  test_compact_runner.cpp
  test_checkpoint.cpp
  test_guard_stop.cpp
  test_checkpoint_process.cpp)
target_link_libraries(powdem_regression_tests PRIVATE powdem_runner GTest::gtest_main powdem_options powdem_warnings)
set(POWDEM_TEST_CACHE ${CMAKE_BINARY_DIR}/test-cache)
target_compile_definitions(powdem_regression_tests PRIVATE POWDEM_TEST_CACHE="${POWDEM_TEST_CACHE}"
                                                   POWDEM_BINARY="$<TARGET_FILE:powdem>")
add_dependencies(powdem_regression_tests powdem)  # CheckpointProcess.* runs `powdem sim`
# Each test runs in its own process (gtest_discover_tests): one thread each, so that
# ctest -j2 uses two cores and timings stay comparable; the cache is shared.
gtest_discover_tests(powdem_regression_tests
  PROPERTIES LABELS regression TIMEOUT 300
             ENVIRONMENT "OMP_NUM_THREADS=1;POWDEM_CACHE=${POWDEM_TEST_CACHE}"
  DISCOVERY_TIMEOUT 60)
