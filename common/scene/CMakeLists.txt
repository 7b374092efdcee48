# Scenes on top of the engine (packing, samples, crushing); still free of I/O.
add_library(powdem_scene STATIC
  src/geometry.cpp
  src/packing.cpp
  src/sample.cpp
  src/crush.cpp
  src/crush_summary.cpp
  src/curve_recorder.cpp
  src/loading.cpp
  src/crush_spec.cpp
  src/spec_core.cpp
  src/compact.cpp
  src/compact_cell.cpp
  src/compact_measure.cpp
  src/compact_pack.cpp
  src/compact_spec.cpp
  src/scene_bytes.cpp)
target_include_directories(powdem_scene PUBLIC include)
target_link_libraries(powdem_scene PUBLIC powdem_dem powdem_analysis powdem_options PRIVATE powdem_warnings)
