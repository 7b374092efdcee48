// `powdem sim`: one replica in this process (run_replica), no coordinator; with
// --checkpoint-every it writes OUT/checkpoint.bin at that wall-time interval, with --resume
// it continues from it (docs/FORMATS.md, "Checkpoints").
#include "sim.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <unistd.h>
#include "client.hpp"
#include "powdem/io/replica.hpp"
#include "powdem/io/spec.hpp"

namespace powdem::client {

int cmd_sim(const SimOptions& o) {
  if ((o.checkpoint_every > 0.0 || o.resume) && o.out_dir.empty())
    throw ClientError(kUsage, "--checkpoint-every and --resume need --out DIR (the checkpoint is DIR/checkpoint.bin)");
  if (o.checkpoint_every < 0.0) throw ClientError(kUsage, "--checkpoint-every must be > 0 seconds");
  nlohmann::json spec = read_spec_file(o.spec_file, [&](nlohmann::json& s) {
    if (!o.sample.empty() && s.is_object()) s["sample"]["sample_file"] = o.sample;
  });
  const std::string ck_file = o.out_dir + "/checkpoint.bin";
  try {
    // The seed of replica `replica` of this job, as a worker would use it.
    spec["seed"] = io::replica_seed(spec.value("seed", std::uint64_t{1}), static_cast<std::uint64_t>(o.replica));
    io::ReplicaOptions options;
    options.out_dir = o.out_dir;
    options.threads = o.threads;
    const bool tty = ::isatty(STDERR_FILENO);
    if (o.resume) {
      options.checkpoints.resume = io::read_checkpoint_file(ck_file);
      const io::CheckpointSummary s = io::checkpoint_summary(options.checkpoints.resume);
      std::fprintf(stderr, "resuming from %s: step %lld, strain %.4f of %.4f\n", ck_file.c_str(), s.step, s.strain,
                   s.strain_max);
    }
    if (o.checkpoint_every > 0.0) {
      options.checkpoints.every_seconds = o.checkpoint_every;
      options.checkpoints.write = [&, tty](std::vector<std::uint8_t> bytes, const io::CheckpointSummary& s) {
        const auto t0 = std::chrono::steady_clock::now();
        io::write_checkpoint_file(ck_file, bytes);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        // One line per checkpoint, on a terminal or in a log.
        std::fprintf(stderr, "%scheckpoint: step %lld, strain %.4f, %zu bytes written in %.1f ms -> %s\n",
                     tty ? "\n" : "", s.step, s.strain, s.bytes, ms, ck_file.c_str());
        std::fflush(stderr);
      };
    }
    // A progress line on a terminal only (a log file would get a line per 100 steps).
    auto progress = [tty](const io::ReplicaProgress& p) {
      if (tty) std::fprintf(stderr, "\rstrain %.4f / %.4f  (%lld steps) ", p.strain, p.strain_max, p.steps);
      return true;
    };
    const io::ReplicaOutput out = io::run_replica(spec, options, progress);
    if (tty) std::fprintf(stderr, "\n");
    // The result is written: the checkpoint has served.
    if (o.checkpoint_every > 0.0 || o.resume) {
      std::error_code ec;
      std::filesystem::remove(ck_file, ec);
    }
    std::printf("%s\n", out.result.dump(2).c_str());
    if (const auto& q = out.result.at("quasi_static"); !q.value("ok", true))
      std::fprintf(stderr,
                   "warning: not quasi-static: mean platen force imbalance %.3g above %.3g "
                   "(%s.numerics.imbalance_max; inertial number %.3g): lower the loading rate\n",
                   q.value("force_imbalance_mean", 0.0), q.value("imbalance_max", 0.0),
                   out.result.value("test", std::string("crush")).c_str(), q.value("inertial_number", 0.0));
    if (out.result.contains("stopped_by")) {
      const auto& s = out.result.at("stopped_by");
      std::fprintf(stderr, "warning: stopped by the %s guard at step %lld (strain %.4f), after the result was "
                   "established: the result and curve are those up to there (%s)\n",
                   s.value("guard", std::string()).c_str(), s.value("step", 0LL), s.value("strain", 0.0),
                   s.value("message", std::string()).c_str());
    }
    if (!o.out_dir.empty()) std::printf("written to %s\n", o.out_dir.c_str());
    return kOk;
  } catch (const io::SpecError& e) {
    throw ClientError(kBadSpec, o.spec_file + ": " + e.what());
  } catch (const io::CheckpointError& e) {
    const std::string what = e.what();
    // read_checkpoint_file names the file itself.
    throw ClientError(kError, what.rfind(ck_file, 0) == 0 ? what : "cannot resume from " + ck_file + ": " + what);
  } catch (const io::RunError& e) {
    throw ClientError(kError, "run failed: " + std::string(e.what()));
  }
}

}  // namespace powdem::client
