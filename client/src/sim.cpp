// `powdem sim`: one replica in this process (run_replica), no coordinator.
#include <cstdio>
#include <unistd.h>
#include "client.hpp"
#include "powdem/io/replica.hpp"
#include "powdem/io/spec.hpp"

namespace powdem::client {

int cmd_sim(const std::string& spec_file, const std::string& out_dir, const std::string& sample, int threads,
            long long replica) {
  nlohmann::json spec;
  try {
    spec = io::read_json_file(spec_file);
    if (!sample.empty()) spec["sample"]["sample_file"] = sample;
    io::check_job_spec(spec);
    // The seed of replica `replica` of this job, as a worker would use it.
    spec["seed"] = io::replica_seed(spec.value("seed", std::uint64_t{1}), static_cast<std::uint64_t>(replica));
    io::ReplicaOptions options;
    options.out_dir = out_dir;
    options.threads = threads;
    // A progress line on a terminal only (a log file would get a line per 100 steps).
    const bool tty = ::isatty(STDERR_FILENO);
    auto progress = [tty](const io::ReplicaProgress& p) {
      if (tty) std::fprintf(stderr, "\rstrain %.4f / %.4f  (%lld steps) ", p.strain, p.strain_max, p.steps);
      return true;
    };
    const io::ReplicaOutput out = io::run_replica(spec, options, progress);
    if (tty) std::fprintf(stderr, "\n");
    std::printf("%s\n", out.result.dump(2).c_str());
    if (const auto& q = out.result.at("quasi_static"); !q.value("ok", true))
      std::fprintf(stderr,
                   "warning: not quasi-static: mean platen force imbalance %.3g above %.3g "
                   "(%s.numerics.imbalance_max; inertial number %.3g): lower the loading rate\n",
                   q.value("force_imbalance_mean", 0.0), q.value("imbalance_max", 0.0),
                   out.result.value("test", std::string("crush")).c_str(), q.value("inertial_number", 0.0));
    if (!out_dir.empty()) std::printf("written to %s\n", out_dir.c_str());
    return kOk;
  } catch (const io::SpecError& e) {
    throw ClientError(kBadSpec, spec_file + ": " + e.what());
  } catch (const io::RunError& e) {
    throw ClientError(kError, "run failed: " + std::string(e.what()));
  }
}

}  // namespace powdem::client
