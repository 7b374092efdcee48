add_executable(powdem_physics_tests
  test_contact_laws.cpp
  test_bonds.cpp
  test_integration.cpp
  test_invariance.cpp
  test_time_step.cpp
  test_virial.cpp
  test_strain_rate.cpp
  test_checkpoint.cpp
  test_thread_tuner.cpp
  test_rebuild_affine.cpp
  test_thread_switching.cpp
  test_run_while.cpp
  test_work_shares.cpp)
# test_thread_tuner.cpp and test_work_shares.cpp test the engine's private ThreadTuner
# (threads.hpp) and the threads' cut (work_shares.hpp).
target_include_directories(powdem_physics_tests PRIVATE ${PROJECT_SOURCE_DIR}/common/dem/src)
target_link_libraries(powdem_physics_tests PRIVATE powdem_dem GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(powdem_physics_tests PROPERTIES LABELS physics DISCOVERY_TIMEOUT 60)
