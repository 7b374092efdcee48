// Packing fraction, coordination and cost of the packing generator against its
// preparation friction: `powdem-packing-probe N FRICTION [SEED]` prints one JSON line.
#include <cstdio>
#include <cstdlib>
#include "powdem/scene/packing.hpp"

int main(int argc, char** argv) {
  if (argc < 3) { std::fprintf(stderr, "usage: %s N FRICTION [SEED]\n", argv[0]); return 2; }
  powdem::scene::PackingSpec spec;
  spec.particles = std::atoi(argv[1]);
  spec.friction = std::atof(argv[2]);
  if (argc > 3) spec.seed = std::strtoull(argv[3], nullptr, 10);
  const auto p = powdem::scene::make_packing(spec, [](double f, long long s) {
    std::fprintf(stderr, "  step %lld fraction %.4f\n", s, f);
  });
  std::printf("{\"particles\": %d, \"friction\": %g, \"seed\": %llu, \"fraction\": %.4f, \"coordination\": %.3f, "
              "\"max_overlap\": %.3g, \"steps\": %lld, \"seconds\": %.2f}\n",
              spec.particles, spec.friction, (unsigned long long)spec.seed, p.fraction, p.coordination,
              p.max_overlap, p.steps, p.seconds);
}
