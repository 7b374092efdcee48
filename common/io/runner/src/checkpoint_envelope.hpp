#pragma once
// The runner's checkpoint envelope (internal to powdem_runner): a scene's checkpoint bytes
// with the test type, the spec hash and the progress they were written at.
#include <span>
#include <vector>
#include "powdem/io/replica.hpp"

namespace powdem::io::detail {

std::vector<std::uint8_t> wrap_checkpoint(const CheckpointSummary& summary, std::span<const std::uint8_t> scene);
// The scene's bytes inside `bytes` (a view into it); fills `summary`. CheckpointError if
// the envelope is not readable.
std::span<const std::uint8_t> unwrap_checkpoint(std::span<const std::uint8_t> bytes, CheckpointSummary& summary);

}  // namespace powdem::io::detail
