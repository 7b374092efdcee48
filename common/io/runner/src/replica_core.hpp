#pragma once
// What every test type's runner shares (internal to powdem_runner): the sample source, error
// mapping, snapshots, the common core of the result and the output files.
#include <optional>
#include <string>
#include <string_view>
#include <nlohmann/json.hpp>
#include "powdem/io/replica.hpp"
#include "powdem/scene/packing.hpp"
#include "powdem/scene/sample.hpp"
#include "powdem/scene/spec_core.hpp"

namespace powdem::dem { class System; }
namespace powdem::scene { struct StoppedBy; }

namespace powdem::io::detail {

// Runs `body`, turning what the scenes throw into the runner's errors: a numerical guard
// or any other failure is a RunError ("numerical failure: ..."), a cancellation a RunError,
// std::invalid_argument (a spec the scene refuses) a SpecError, checkpoint bytes the scene
// or the engine cannot use a CheckpointError.
void guarded(const std::function<void()>& body);

// Where a replica's particles come from: the spec's sample file (centred, taken as already
// prepared) or the cached packing the sample is cut from.
struct SampleSource {
  std::optional<scene::Sample> sample;
  std::optional<scene::Packing> packing;
};
SampleSource sample_source(const scene::SpecCore& spec);  // call inside guarded()

// VTK and section PNG of the system's current state in dir: snapshot-TAG.vtp and
// section-TAG.png, coloured by coordination, with broken bridges counted per particle.
void write_snapshot(const std::string& dir, const std::string& tag, const dem::System& sys);
// The section through the loading axis (plane x = centroid) coloured by coordination, as
// result.json stores it (io/section_cut.hpp).
nlohmann::json section_of(const dem::System& sys, const std::string& label, double strain);
std::string strain_tag(double strain);  // "0.0200"

// The common core of every result (schemas/result.schema.json, top level).
struct CoreResult {
  long long steps = 0;
  double wall_seconds = 0.0, particle_steps_per_second = 0.0;
  struct QuasiStatic {
    bool ok = true;
    double force_imbalance_mean = 0.0, force_imbalance_max = 0.0, energy_ratio_max = 0.0;
    double inertial_number = 0.0;
    // The threshold of the test's criterion (schemas/result.schema.json, quasi_static): crush
    // decides on the mean force imbalance (imbalance_max), compact on the mean energy ratio
    // (energy_ratio_mean against energy_ratio_limit). Written only when set.
    std::optional<double> imbalance_max, energy_ratio_mean, energy_ratio_limit;
  } quasi_static;
  double max_overlap = 0.0;  // guards
  long long escaped = 0;
  nlohmann::json numerics_used = nlohmann::json::object();
};
// test: the block's name; spec_json: the replica's spec with every default filled.
nlohmann::json result_core(std::string_view test, const scene::SpecCore& spec, const CoreResult& core,
                           const scene::Packing* packing, nlohmann::json spec_json);

// result.json's stopped_by: {guard, message, step, strain} (schemas/result.schema.json).
nlohmann::json stopped_by_json(const scene::StoppedBy& s);

// Writes result.json and curve.csv into options.out_dir (nothing if it is empty), and the
// prepared sample as sample-initial.xyzr when given; a failed write is a RunError.
void write_outputs(const ReplicaOptions& options, const ReplicaOutput& out, const scene::Sample* initial);

}  // namespace powdem::io::detail
