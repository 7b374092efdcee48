// Which instruction set the force kernel runs (system.hpp, KernelIsa): the CPU's best
// unless POWDEM_ISA or set_kernel_isa says otherwise.
#include <atomic>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include "isa.hpp"

namespace powdem::dem {

namespace {
std::atomic<int> chosen{-1};  // -1: not chosen yet
}  // namespace

KernelIsa kernel_isa_named(const std::string& name, const std::string& what) {
  for (const KernelIsa isa : {KernelIsa::Generic, KernelIsa::Avx2}) {
    if (name != kernel_isa_name(isa)) continue;
    if (!kernel_isa_supported(isa))
      throw std::invalid_argument(what + ": this CPU or build has no " + name + " kernel (use generic)");
    return isa;
  }
  throw std::invalid_argument(what + ": unknown instruction set (generic or avx2)");
}

const char* kernel_isa_name(KernelIsa isa) { return isa == KernelIsa::Avx2 ? "avx2" : "generic"; }

bool kernel_isa_supported(KernelIsa isa) {
  if (isa == KernelIsa::Generic) return true;
#if POWDEM_HAVE_AVX2_KERNELS
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

KernelIsa kernel_isa() {
  int v = chosen.load(std::memory_order_relaxed);
  if (v >= 0) return KernelIsa(v);
  // The first call: from the environment (every racing caller gets the same answer, and a
  // choice set_kernel_isa made meanwhile is kept).
  const char* env = std::getenv("POWDEM_ISA");
  const KernelIsa best = kernel_isa_supported(KernelIsa::Avx2) ? KernelIsa::Avx2 : KernelIsa::Generic;
  const KernelIsa mine = env && *env ? kernel_isa_named(env, std::string("POWDEM_ISA=") + env) : best;
  chosen.compare_exchange_strong(v, int(mine), std::memory_order_relaxed);
  return KernelIsa(chosen.load(std::memory_order_relaxed));
}

void set_kernel_isa(KernelIsa isa) {
  if (!kernel_isa_supported(isa))
    throw std::invalid_argument(std::string("instruction set ") + kernel_isa_name(isa) +
                                " is not supported by this CPU or build");
  chosen.store(int(isa), std::memory_order_relaxed);
}

}  // namespace powdem::dem
