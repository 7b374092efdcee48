# The engine: standard library, Eigen and OpenMP only (no JSON, sockets, databases, files).
add_library(powdem_dem STATIC
  src/neighbour.cpp
  src/forces.cpp
  src/system.cpp
  src/contact_model.cpp
  src/checkpoint.cpp
  src/guard_kind.cpp
  src/isa.cpp)
target_include_directories(powdem_dem PUBLIC include)
target_link_libraries(powdem_dem PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX powdem_options
                                 PRIVATE powdem_warnings)
# The force pass's functions each from a cache line's start: their code's alignment then
# depends on their own code only. A change elsewhere in forces.cpp (the partition code,
# not the walk) moved the one-thread walk by 5 % (266 -> 282 us per step on the shared
# agglomerate, docs/BENCHMARKS.md, issue 12 session 13); with this, 267 again.
set_source_files_properties(src/forces.cpp PROPERTIES COMPILE_OPTIONS "-falign-functions=64")
