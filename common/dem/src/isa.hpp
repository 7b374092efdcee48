#pragma once
// The force kernel's instruction sets (KernelIsa, system.hpp): an AVX2 entry point is
// compiled beside the baseline one where the compiler can target it (GCC or Clang on
// x86-64). In a `native` build the baseline entry point is already tuned for the build
// machine, and the AVX2 one adds nothing to it.
#include "powdem/dem/system.hpp"

#if defined(__x86_64__) && defined(__GNUC__)
#define POWDEM_HAVE_AVX2_KERNELS 1
#else
#define POWDEM_HAVE_AVX2_KERNELS 0
#endif
