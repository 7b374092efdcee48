add_executable(powdem_physics_tests
  test_contact_laws.cpp
  test_bonds.cpp
  test_integration.cpp
  test_invariance.cpp
  test_time_step.cpp
  test_virial.cpp
  test_strain_rate.cpp
  test_checkpoint.cpp)
target_link_libraries(powdem_physics_tests PRIVATE powdem_dem GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(powdem_physics_tests PROPERTIES LABELS physics DISCOVERY_TIMEOUT 60)
