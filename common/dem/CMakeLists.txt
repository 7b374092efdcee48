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
