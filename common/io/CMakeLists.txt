# common/io: two libraries.
#
# powdem_io, engine-free: JSON specs and results checked against the embedded schemas, and
# the file formats (xyzr, sample file, VTK, section PNG, curve CSV, gnuplot plots, text
# files). This is all powdemd and the client link: no engine, no scenes, no OpenMP.
#
# powdem_runner: the replica runner (JSON spec -> scene structs -> scene run -> result JSON,
# curve CSV, snapshots) and the packing cache; it links the scenes and so the engine.
# powdem-worker and `powdem sim` use it.

# The schemas are embedded at build time, so installed binaries need no path to schemas/.
set(_schemas ${PROJECT_SOURCE_DIR}/schemas)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${_schemas}/job.schema.json ${_schemas}/result.schema.json ${CMAKE_CURRENT_SOURCE_DIR}/src/schema_texts.hpp.in)
file(READ ${_schemas}/job.schema.json POWDEM_JOB_SCHEMA)
file(READ ${_schemas}/result.schema.json POWDEM_RESULT_SCHEMA)
configure_file(src/schema_texts.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/powdem/io/schema_texts.hpp @ONLY)

add_library(powdem_io STATIC
  src/spec_check.cpp
  src/json_text.cpp
  src/text_file.cpp
  src/xyzr.cpp
  src/sample_file.cpp
  src/vtk.cpp
  src/section_png.cpp
  src/section_cut.cpp
  src/curve_csv.cpp
  src/curve_plot.cpp
  src/weibull_json.cpp
  src/cost_estimate.cpp)
target_include_directories(powdem_io
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(powdem_io
  PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen powdem_analysis powdem_options
  PRIVATE valijson PNG::PNG powdem_warnings)

add_library(powdem_runner STATIC
  runner/src/scene_spec.cpp
  runner/src/replica.cpp
  runner/src/replica_core.cpp
  runner/src/test_types.cpp
  runner/src/crush_runner.cpp
  runner/src/compact_runner.cpp
  runner/src/packing_cache.cpp
  runner/src/checkpoint_file.cpp)
target_include_directories(powdem_runner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/runner/include)
target_link_libraries(powdem_runner
  PUBLIC powdem_io powdem_scene powdem_analysis powdem_options
  PRIVATE powdem_warnings)
