// Which instruction set the force kernel runs (system.hpp, KernelIsa): the CPU's best
// unless POWDEM_ISA or set_kernel_isa says otherwise.
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>
#include "isa.hpp"

namespace powdem::dem {

namespace {
std::atomic<int> chosen{-1};  // -1: not chosen yet
std::mutex choosing;

KernelIsa from_environment() {
  const char* env = std::getenv("POWDEM_ISA");
  if (!env || !*env) return kernel_isa_supported(KernelIsa::Avx2) ? KernelIsa::Avx2 : KernelIsa::Generic;
  for (const KernelIsa isa : {KernelIsa::Generic, KernelIsa::Avx2}) {
    if (std::strcmp(env, kernel_isa_name(isa)) != 0) continue;
    if (!kernel_isa_supported(isa))
      throw std::invalid_argument(std::string("POWDEM_ISA=") + env + ": this CPU or build has no " + env +
                                  " kernel (use generic)");
    return isa;
  }
  throw std::invalid_argument(std::string("POWDEM_ISA=") + env + ": unknown instruction set (generic or avx2)");
}
}  // namespace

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
  if (v < 0) {
    const std::lock_guard<std::mutex> lock(choosing);
    v = chosen.load(std::memory_order_relaxed);
    if (v < 0) {
      v = int(from_environment());
      chosen.store(v, std::memory_order_relaxed);
    }
  }
  return KernelIsa(v);
}

void set_kernel_isa(KernelIsa isa) {
  if (!kernel_isa_supported(isa))
    throw std::invalid_argument(std::string("instruction set ") + kernel_isa_name(isa) +
                                " is not supported by this CPU or build");
  chosen.store(int(isa), std::memory_order_relaxed);
}

}  // namespace powdem::dem
