# Shared compile options: every target links powdem_options and powdem_warnings.
add_library(powdem_options INTERFACE)
target_compile_features(powdem_options INTERFACE cxx_std_20)
# -O3 with -march=x86-64-v2 would be faster still but is not portable to every CI host;
# -fno-math-errno lets sqrt inline without changing IEEE results (determinism kept).
target_compile_options(powdem_options INTERFACE
  $<$<CONFIG:Release>:-O3>
  -fno-math-errno)
option(POWDEM_NATIVE "Tune for the build machine (-march=native)" OFF)
if(POWDEM_NATIVE)
  target_compile_options(powdem_options INTERFACE -march=native)
endif()
option(POWDEM_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
if(POWDEM_SANITIZE)
  target_compile_options(powdem_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(powdem_options INTERFACE -fsanitize=address,undefined)
endif()

add_library(powdem_warnings INTERFACE)
target_compile_options(powdem_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
