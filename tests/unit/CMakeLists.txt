# Unit tests: analytic analysis and output formats (shared file: append, keep it valid).
add_executable(powdem_unit_tests
  test_fragments.cpp
  test_strength.cpp
  test_behaviour.cpp
  test_weibull.cpp
  test_weibull_analysis.cpp
  test_weibull_scaling.cpp)
target_link_libraries(powdem_unit_tests PRIVATE powdem_analysis GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(powdem_unit_tests)

# Output formats (common/io writers and readers).
add_executable(powdem_format_tests
  test_xyzr_sample.cpp
  test_vtk_csv.cpp
  test_section_png.cpp
  test_section_cut.cpp
  test_text_file.cpp
  test_weibull_json.cpp)
target_link_libraries(powdem_format_tests PRIVATE powdem_io GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(powdem_format_tests)

# Job specs (schemas/ and common/io/src/spec*.cpp).
add_executable(test_spec_check test_spec_check.cpp)
target_link_libraries(test_spec_check PRIVATE powdem_io valijson GTest::gtest_main powdem_options powdem_warnings)
target_compile_definitions(test_spec_check PRIVATE POWDEM_SCHEMA_DIR="${PROJECT_SOURCE_DIR}/schemas")
gtest_discover_tests(test_spec_check)
# The strict JSON parser of spec files and wire bodies (common/io/src/json_text.cpp).
add_executable(test_json_text test_json_text.cpp)
target_link_libraries(test_json_text PRIVATE powdem_io GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_json_text)
# JSON -> scene structs (common/io/runner/src/scene_spec.cpp).
add_executable(test_spec_parse test_spec_parse.cpp)
target_link_libraries(test_spec_parse PRIVATE powdem_runner GTest::gtest_main powdem_options powdem_warnings)
target_compile_definitions(test_spec_parse PRIVATE POWDEM_SCHEMA_DIR="${PROJECT_SOURCE_DIR}/schemas")
gtest_discover_tests(test_spec_parse)

# Scene geometry: near pairs and lens volumes (common/scene/src/geometry.cpp).
add_executable(test_geometry test_geometry.cpp)
target_link_libraries(test_geometry PRIVATE powdem_scene GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_geometry)

# The wire (common/proto): hostile frames, round trips, key files, endpoints, ZAP.
add_executable(test_envelope test_envelope_fuzz.cpp test_envelope_security.cpp)
target_link_libraries(test_envelope PRIVATE powdem_proto spdlog::spdlog GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_envelope)

# deploy/verify-systemd.sh: the systemd units as `cmake --install` writes them pass
# `systemd-analyze verify` (about 1 s; skipped, exit 77, where systemd-analyze is missing).
add_test(NAME deploy.verify_systemd COMMAND ${PROJECT_SOURCE_DIR}/deploy/verify-systemd.sh ${PROJECT_BINARY_DIR})
set_tests_properties(deploy.verify_systemd PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60 LABELS deploy)

# Loading controller of the strain-driven scenes (common/scene/src/loading.cpp).
add_executable(test_loading test_loading.cpp)
target_link_libraries(test_loading PRIVATE powdem_scene GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_loading)
# The quasi-static evidence the crushing and compaction summaries share (crush_summary.hpp).
add_executable(test_quasi_static_evidence test_quasi_static_evidence.cpp)
target_link_libraries(test_quasi_static_evidence PRIVATE powdem_scene GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_quasi_static_evidence)

# The admission estimate of a replica's cost (common/io/src/cost_estimate.cpp) against the
# steps the runner's scenes take for small specs (seconds of CPU; the service tests' packings).
add_executable(test_cost_estimate test_cost_estimate.cpp)
target_link_libraries(test_cost_estimate PRIVATE powdem_runner GTest::gtest_main powdem_options powdem_warnings)
target_compile_definitions(test_cost_estimate PRIVATE POWDEM_TEST_CACHE="${PROJECT_BINARY_DIR}/tests/service/packing-cache")
gtest_discover_tests(test_cost_estimate PROPERTIES TIMEOUT 300 DISCOVERY_TIMEOUT 30)
# Files a job spec names (sample files): regular, bounded (common/io/src/text_file.cpp).
add_executable(test_input_file test_input_file.cpp)
target_link_libraries(test_input_file PRIVATE powdem_io GTest::gtest_main powdem_options powdem_warnings)
gtest_discover_tests(test_input_file)
