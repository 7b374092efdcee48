# common/analysis: pure computation on results (standard library only: no I/O, no engine).
add_library(powdem_analysis STATIC
  src/fragments.cpp
  src/strength.cpp
  src/behaviour.cpp
  src/weibull.cpp
  src/weibull_core.cpp src/weibull_analysis.cpp src/weibull_profile.cpp src/weibull_scaling.cpp src/stats_special.cpp
  src/rumpf.cpp
  src/loading_branch.cpp)
target_include_directories(powdem_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powdem_analysis PUBLIC powdem_options PRIVATE powdem_warnings)
