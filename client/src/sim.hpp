#pragma once
// `powdem sim` with checkpoints (sim.cpp; docs/FORMATS.md, "Checkpoints").
#include <string>

namespace powdem::client {

struct SimOptions {
  std::string spec_file, out_dir, sample;
  int threads = 1;
  long long replica = 0;
  // > 0: write OUT/checkpoint.bin (atomically) at this wall-time interval, s.
  double checkpoint_every = 0.0;
  // Continue from OUT/checkpoint.bin instead of from the beginning.
  bool resume = false;
};

int cmd_sim(const SimOptions& options);

}  // namespace powdem::client
