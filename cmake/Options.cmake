# Shared compile options: every target links powdem_options and powdem_warnings.
add_library(powdem_options INTERFACE)
target_compile_features(powdem_options INTERFACE cxx_std_20)
# -O3 with -march=x86-64-v2 would be faster still but is not portable to every CI host;
# -fno-math-errno lets sqrt inline without changing IEEE results (determinism kept).
# -ffp-contract=off: no fused multiply-add where the target has one (POWDEM_NATIVE), so
# that every inlined copy of a contact law rounds alike and results stay bitwise the same
# for every thread count (without it GCC may fuse differently in the boundary-pair and the
# owned-pair phases). No effect on the default x86-64 target, which has no FMA.
# -fno-trapping-math (no program here enables floating-point traps) lets the compiler
# compute both sides of a branch, which vectorises the batched contact loop (forces.cpp);
# it changes no result.
target_compile_options(powdem_options INTERFACE
  $<$<CONFIG:Release>:-O3>
  -fno-math-errno -ffp-contract=off -fno-trapping-math)
# Eigen's SSE2 code for 3-vectors splits each into a packet of 2 and a scalar and shuffles
# between them; plain scalar code runs the engine's force pass 13 % faster on the same
# instruction count (docs/BENCHMARKS.md, issue 12). Defined for every target, so that
# every translation unit sees the same Eigen types.
target_compile_definitions(powdem_options INTERFACE EIGEN_DONT_VECTORIZE)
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
