// powdem-bench: particle-steps per second of the engine on the standard scenes of issue 2,
// a 5000-particle DMT agglomerate (2R = 100 nm, mu = 0.5) squeezed between platens, and
// the same sample as a bonded aggregate. Prints one JSON object with --json.
//
//   powdem-bench --scene agglomerate|aggregate|repulsive --threads N --steps K
//                [--sample FILE [--file-order]] [--export FILE] [--particles 5000] [--json]
//                [--thread-policy adaptive|fixed] [--background-load [--load-after-warmup]]
//                [--step-times FILE]
//                [--isa auto|generic|avx2] [--phase-times] [--lockstep-control]
//                [--alternate-threads]
//
// --sample crushes the particles of an "x y z r" file (metres) instead of cutting one from
// the cached packing, so the very same particles can be run in another code; they are put in
// scene::spatial_order first, as cut_sample's are (the threads' ranges; LAMMPS sorts its
// atoms spatially too), unless --file-order; --export
// writes the prepared sample in that format. "repulsive" is the same sample with adhesion
// and friction switched off (Hertz only): the cost of the physics a scene does not enable.
// --thread-policy fixed runs every step with exactly --threads threads (adaptive, the
// engine's default, may use fewer when measured faster); --background-load starts a child
// process that keeps one core busy (the shared-host case) from before the warm-up, so the
// run starts on a shared host, as a worker started beside another job does; with
// --load-after-warmup the child starts after the warm-up, so the adaptive policy, settled on
// an idle host, has to notice the busy core during the timed steps (what a load that comes
// mid-run costs);
// --step-times writes each timed step's wall time and thread count (how the adaptive policy
// behaves step by step); --phase-times reports, per thread, the wall time of each phase
// of the step (System::phase_times: where a two-thread step goes, docs/BENCHMARKS.md).
// --lockstep-control measures the ceiling of any step-synchronised split of this work on
// this host: --threads independent copies of the scene (no data shared), stepped either all
// by one thread in turn ("serial") or one copy per thread with a barrier after every step
// ("lockstep"), alternated in blocks of 100 steps in the same process so that both see the
// same host. Lockstep / serial is what two threads can give at best when they meet once
// per step: the engine's own two-thread run on a sample of twice the copy's size has the
// same work per thread and step (run it with --particles halved).
// --alternate-threads times the engine itself on one thread and on --threads threads
// (fixed), alternated in blocks of 100 steps on the same System (the results are the same
// bits with any thread count, so the run is one trajectory): each block of --threads
// threads is compared with the one-thread block just before it, both seeing the host of
// the same fraction of a second. The first 10 steps of each block (the new partition, the
// ranges' data moving between the cores' caches) are timed but left out of the per-block
// ratios and the median steps. Prints the median of the per-block ratios, the ratio at the
// median step and the overall one.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <exception>
#include <cstdio>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>
#include <sys/wait.h>
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <omp.h>
#include "powdem/io/packing_cache.hpp"
#include "powdem/io/xyzr.hpp"
#include "powdem/scene/crush.hpp"
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>  // instruction counts of the timed steps only (--instr-atstart=no)
#else
#define CALLGRIND_START_INSTRUMENTATION
#define CALLGRIND_STOP_INSTRUMENTATION
#endif

using namespace powdem;

namespace {
// The platens squeezing the sample at the default crushing speed (crush.numerics.loading_rate),
// as in a crushing run.
void squeeze(dem::System& sys, const scene::CrushSpec& spec, const scene::CrushSetup& setup) {
  const double v = 0.5 * spec.crush.numerics.loading_rate / setup.contact_time * setup.sample_height;
  sys.set_platen_velocity(0, dem::Vec3(0, 0, v));
  sys.set_platen_velocity(1, dem::Vec3(0, 0, -v));
}

// The two alternated modes (--lockstep-control, --alternate-threads) switch every kBlock steps.
constexpr long long kBlock = 100;
std::chrono::steady_clock::time_point now() { return std::chrono::steady_clock::now(); }
// The median of x (0 when empty).
double median_of(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  return x.empty() ? 0.0 : x[x.size() / 2];
}

// --lockstep-control (see the header): `copies` independent crushing runs of `sample`.
int lockstep_control(const scene::CrushSpec& spec, const scene::Sample& sample, int copies, long long steps,
                     bool as_json) {
  std::vector<dem::System> sys;
  scene::CrushSetup setup;
  for (int c = 0; c < copies; ++c) {
    sys.push_back(scene::make_crush_system(spec, sample, setup));
    sys.back().set_thread_policy({false});
    squeeze(sys.back(), spec, setup);
  }
  double serial = 0.0, parallel = 0.0;
  long long serial_steps = 0, parallel_steps = 0;
  std::vector<double> serial_step, parallel_step;  // per step: all copies' one step each
  const auto secs = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  try {
    omp_set_num_threads(1);  // (each copy's own passes: one thread)
    for (auto& s : sys) s.run(50);  // warm-up
    for (long long done = 0; done < 2 * steps; done += kBlock) {
      const long long n = std::min(kBlock, 2 * steps - done);
      if ((done / kBlock) % 2 == 0) {
        for (long long k = 0; k < n; ++k) {
          const auto t0 = now();
          for (auto& s : sys) s.step();
          serial_step.push_back(secs(t0, now()));
        }
        serial_steps += n;
      } else {
        // (each thread its own slot: a copy that failed stops stepping, the barriers go on)
        std::vector<std::exception_ptr> errors(static_cast<std::size_t>(copies));
#pragma omp parallel num_threads(copies)
        {
          const int t = omp_get_thread_num();
          auto t0 = now();
          for (long long k = 0; k < n; ++k) {
            std::exception_ptr& error = errors[std::size_t(t)];
            try { if (!error) sys[std::size_t(t)].step(); } catch (...) { error = std::current_exception(); }
#pragma omp barrier
            if (t == 0) {
              const auto t1 = now();
              parallel_step.push_back(secs(t0, t1));
              t0 = t1;
            }
          }
        }
        for (const auto& error : errors)
          if (error) std::rethrow_exception(error);
        parallel_steps += n;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "powdem-bench: run failed: %s\n", e.what());
    return 1;
  }
  for (const double t : serial_step) serial += t;
  for (const double t : parallel_step) parallel += t;
  const double n = double(sample.x.size()) * copies;
  const double rs = n * double(serial_steps) / serial, rp = n * double(parallel_steps) / parallel;
  const double ms = median_of(serial_step), mp = median_of(parallel_step);
  nlohmann::json j = {{"control", "lockstep"}, {"copies", copies}, {"particles_per_copy", sample.x.size()},
                      {"steps_each", serial_steps}, {"serial_particle_steps_per_second", rs},
                      {"lockstep_particle_steps_per_second", rp}, {"ratio", rp / rs},
                      {"serial_median_step_seconds", ms}, {"lockstep_median_step_seconds", mp},
                      {"ratio_at_median_step", mp > 0.0 ? ms / mp : 0.0}};
  if (as_json) std::printf("%s\n", j.dump().c_str());
  else std::printf("lockstep control: %d copies x %zu particles, %lld steps each mode in blocks of %lld: serial %.3g, "
                   "lockstep %.3g particle-steps/s, ratio %.3f (at the median step %.3f)\n",
                   copies, sample.x.size(), serial_steps, kBlock, rs, rp, rp / rs, mp > 0.0 ? ms / mp : 0.0);
  return 0;
}

// --alternate-threads (see the header).
int alternate_threads(const scene::CrushSpec& spec, const scene::Sample& sample, int threads, long long steps,
                      bool as_json) {
  scene::CrushSetup setup;
  dem::System sys = scene::make_crush_system(spec, sample, setup);
  sys.set_thread_policy({false});
  squeeze(sys, spec, setup);
  constexpr long long kSettle = 10;
  double one = 0.0, many = 0.0;  // all steps' times
  long long one_steps = 0, many_steps = 0;
  std::vector<double> one_step, many_step;  // the settled steps' times
  std::vector<double> block_ratio;          // per pair: the one-thread block's settled time / the next block's
  try {
    omp_set_num_threads(1);
    sys.run(50);  // warm-up
    double one_block = 0.0;
    for (long long done = 0; done < 2 * steps; done += kBlock) {
      const bool single = (done / kBlock) % 2 == 0;
      omp_set_num_threads(single ? 1 : threads);
      const long long n = std::min(kBlock, 2 * steps - done);
      double settled = 0.0;
      long long k = 0;
      auto t0 = now();
      sys.run_while([&] {  // (a block in one region, as the scenes step)
        const auto t1 = now();
        const double dt = std::chrono::duration<double>(t1 - t0).count();
        t0 = t1;
        if (sys.threads_last_step() != (single ? 1 : threads))
          throw std::runtime_error("a step ran with " + std::to_string(sys.threads_last_step()) + " threads");
        (single ? one : many) += dt;
        if (k >= kSettle) {
          settled += dt;
          (single ? one_step : many_step).push_back(dt);
        }
        return ++k < n;
      });
      (single ? one_steps : many_steps) += n;
      if (single) one_block = settled;
      else if (one_block > 0.0 && n == kBlock) block_ratio.push_back(one_block / settled);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "powdem-bench: run failed: %s\n", e.what());
    return 1;
  }
  omp_set_num_threads(threads);
  const double np = double(sample.x.size());
  const double r1 = np * double(one_steps) / one, rn = np * double(many_steps) / many;
  const double m1 = median_of(one_step), mn = median_of(many_step), mb = median_of(block_ratio);
  const auto [lo, hi] = std::minmax_element(block_ratio.begin(), block_ratio.end());
  nlohmann::json j = {{"alternate", threads}, {"particles", sample.x.size()}, {"steps_each", one_steps},
                      {"block", kBlock}, {"blocks_compared", block_ratio.size()},
                      {"one_thread_particle_steps_per_second", r1}, {"threads_particle_steps_per_second", rn},
                      {"ratio", rn / r1}, {"ratio_at_median_step", mn > 0.0 ? m1 / mn : 0.0},
                      {"median_block_ratio", mb},
                      {"block_ratio_min", block_ratio.empty() ? 0.0 : *lo},
                      {"block_ratio_max", block_ratio.empty() ? 0.0 : *hi}};
  if (as_json) std::printf("%s\n", j.dump().c_str());
  else std::printf("alternated: %zu particles, %lld steps each on 1 and %d threads in blocks of %lld: %d threads / 1 "
                   "median of %zu block pairs %.3f (%.3f-%.3f), at the median step %.3f, overall %.3f\n",
                   sample.x.size(), one_steps, threads, kBlock, threads, block_ratio.size(), mb,
                   block_ratio.empty() ? 0.0 : *lo, block_ratio.empty() ? 0.0 : *hi, mn > 0.0 ? m1 / mn : 0.0,
                   rn / r1);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"powdem-bench: engine speed on the standard crushing scenes"};
  std::string scene_name = "agglomerate", sample_file, export_file, step_times_file;
  int threads = 1, particles = 5000, packing_particles = 20000;
  long long steps = 2000;
  bool as_json = false, background_load = false, load_after_warmup = false, file_order = false, phase_times = false;
  std::string policy = "adaptive", isa = "auto";
  app.add_option("--scene", scene_name, "agglomerate, aggregate or repulsive")
      ->check(CLI::IsMember({"agglomerate", "aggregate", "repulsive"}))->capture_default_str();
  app.add_option("--threads", threads, "OpenMP threads")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--steps", steps, "timed steps")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--particles", particles, "sample size when cut from the packing")->capture_default_str();
  app.add_option("--packing-particles", packing_particles, "packing the sample is cut from")->capture_default_str();
  app.add_option("--sample", sample_file, "x y z r file (m) to run instead")->check(CLI::ExistingFile);
  app.add_flag("--file-order", file_order, "keep the --sample file's particle order (default: spatial order)");
  app.add_option("--export", export_file, "write the prepared sample as x y z r (m)");
  app.add_flag("--json", as_json, "print one JSON object");
  app.add_option("--thread-policy", policy, "adaptive (engine default) or fixed")
      ->check(CLI::IsMember({"adaptive", "fixed"}))->capture_default_str();
  app.add_flag("--background-load", background_load, "a child process keeps one core busy, from before the warm-up");
  app.add_flag("--load-after-warmup", load_after_warmup,
               "with --background-load: the child starts after the warm-up, before the timed steps")
      ->needs("--background-load");
  app.add_option("--step-times", step_times_file, "write 'step seconds threads' per timed step");
  app.add_option("--isa", isa, "force kernel: auto (the CPU's best, or POWDEM_ISA), generic or avx2")
      ->check(CLI::IsMember({"auto", "generic", "avx2"}))->capture_default_str();
  app.add_flag("--phase-times", phase_times, "report each phase's wall time per thread (us per step)");
  bool alternate = false;
  app.add_flag("--alternate-threads", alternate,
               "the engine on 1 and on --threads threads, alternated in blocks of 100 steps (median ratio of neighbouring blocks)");
  bool region_per_step = false;
  app.add_flag("--region-per-step", region_per_step,
               "step the timed steps by System::step(), a parallel region each (default: System::run_while, one region)");
  bool lockstep = false;
  app.add_flag("--lockstep-control", lockstep,
               "--threads independent copies, stepped by one thread in turn or one per thread in lockstep");
  CLI11_PARSE(app, argc, argv);
  try {
    if (isa != "auto") dem::set_kernel_isa(dem::kernel_isa_named(isa, "--isa " + isa));
    isa = dem::kernel_isa_name(dem::kernel_isa());  // (what runs: auto resolved)
  } catch (const std::exception& e) {
    std::fprintf(stderr, "powdem-bench: %s\n", e.what());
    return 2;
  }

  omp_set_num_threads(threads);
  dem::set_default_thread_policy({policy == "adaptive"});
  scene::CrushSpec spec;
  spec.diameter = 100e-9;
  spec.particles = particles;
  spec.seed = 1;
  spec.bond_state = scene_name == "aggregate" ? scene::BondState::Aggregate : scene::BondState::Agglomerate;
  if (scene_name == "repulsive") { spec.material.gamma = 0.0; spec.material.mu = 0.0; spec.numerics.rotations = false; }

  scene::Sample raw;
  try {
    if (!sample_file.empty()) {
      const auto d = io::read_xyzr(sample_file);
      if (file_order) {
        raw = {d.x, d.r};
      } else {
        for (const std::uint32_t k : scene::spatial_order(d.x)) {
          raw.x.push_back(d.x[k]);
          raw.r.push_back(d.r[k]);
        }
      }
    } else {
      scene::PackingSpec ps;
      ps.particles = packing_particles;
      raw = scene::cut_sample(io::load_or_make_packing(ps, {}), particles, spec.seed, spec.diameter);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "powdem-bench: %s\n", e.what());
    return 1;
  }
  // A --sample file is taken as prepared (e.g. one written by --export).
  const bool fresh = sample_file.empty();
  scene::Preparation prep;
  try {
    if (spec.bond_state == scene::BondState::Aggregate) {
      if (fresh) prep = scene::prepare_aggregate(raw, spec.material);
      else prep.sample = raw;
    } else {
      prep = scene::prepare_agglomerate(raw, spec.material, spec.numerics, fresh);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "powdem-bench: sample preparation failed: %s\n", e.what());
    return 1;
  }
  if (!export_file.empty()) io::write_xyzr(export_file, prep.sample.x, prep.sample.r, "powdem-bench sample (m): x y z r");

  scene::CrushSetup setup;
  if (lockstep) return lockstep_control(spec, prep.sample, threads, steps, as_json);
  if (alternate) {
    if (threads < 2) {
      std::fprintf(stderr, "powdem-bench: --alternate-threads needs --threads of 2 or more\n");
      return 2;
    }
    return alternate_threads(spec, prep.sample, threads, steps, as_json);
  }
  dem::System sys = scene::make_crush_system(spec, prep.sample, setup);
  squeeze(sys, spec, setup);
  const long long rebuilds0 = sys.rebuild_count();
  double wall = 0.0;
  std::map<int, long long> threads_used;  // steps per thread count
  std::vector<std::pair<double, int>> step_times;
  std::vector<char> rebuilt;  // per timed step: a neighbour rebuild happened in it
  pid_t busy = -1;
  try {
    const auto start_load = [&] {
      busy = fork();
      if (busy < 0) throw std::runtime_error("--background-load: fork failed");
      if (busy == 0) {  // child: one busy core until killed
        volatile unsigned long long x = 0;
        for (;;) x = x + 1;
      }
      usleep(100000);
    };
    if (background_load && !load_after_warmup) start_load();
    sys.run(50);  // warm-up: first neighbour build, caches (and the thread policy's first probe)
    if (background_load && load_after_warmup) start_load();
    if (phase_times) sys.set_phase_timing(true);
    CALLGRIND_START_INSTRUMENTATION;
    step_times.reserve(std::size_t(steps));
    rebuilt.reserve(std::size_t(steps));
    const auto t0 = now();
    auto t = t0;
    long long builds = sys.rebuild_count();
    // The scenes' way to step (System::run_while: one parallel region for all steps); a
    // clock read per step: ~25 ns of a >= 100 us step.
    long long k = 0;
    const auto after_each = [&] {
      const auto t1 = now();
      step_times.emplace_back(std::chrono::duration<double>(t1 - t).count(), sys.threads_last_step());
      rebuilt.push_back(sys.rebuild_count() != builds);
      builds = sys.rebuild_count();
      t = t1;
      ++threads_used[sys.threads_last_step()];
      return ++k < steps;
    };
    if (region_per_step) {
      while (k < steps) {
        sys.step();
        after_each();
      }
    } else {
      sys.run_while(after_each);
    }
    wall = std::chrono::duration<double>(now() - t0).count();
    CALLGRIND_STOP_INSTRUMENTATION;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "powdem-bench: run failed: %s\n", e.what());
    if (busy > 0) { kill(busy, SIGKILL); waitpid(busy, nullptr, 0); }
    return 1;
  }
  if (busy > 0) { kill(busy, SIGKILL); waitpid(busy, nullptr, 0); }
  if (!step_times_file.empty()) {
    std::FILE* f = std::fopen(step_times_file.c_str(), "w");
    if (!f) { std::fprintf(stderr, "powdem-bench: cannot write %s\n", step_times_file.c_str()); return 1; }
    for (std::size_t k = 0; k < step_times.size(); ++k) std::fprintf(f, "%zu %.9g %d\n", k, step_times[k].first, step_times[k].second);
    std::fclose(f);
  }
  // The median step, the rebuild steps, and the stalls: steps without a rebuild that took
  // over 10x the median. On this VM a vCPU is sometimes held by the host for 4-8 ms at a
  // time; with two threads every such hold stops both (the other waits at the next
  // barrier), so a run's overall rate scatters by +-20 % while its median step does not.
  // Both are reported.
  std::vector<double> times;
  for (const auto& st : step_times) times.push_back(st.first);
  const double median_step = median_of(std::move(times));
  long long stalls = 0, rebuild_steps = 0;
  double stalled = 0.0, rebuild_seconds = 0.0;
  for (std::size_t k = 0; k < step_times.size(); ++k) {
    const double st = step_times[k].first;
    if (rebuilt[k]) {
      ++rebuild_steps;
      rebuild_seconds += st;
    } else if (st > 10.0 * median_step) {
      ++stalls;
      stalled += st - median_step;
    }
  }
  nlohmann::json used = nlohmann::json::object();
  for (const auto& [t, n] : threads_used) used[std::to_string(t)] = n;
  int contacts = 0;
  for (const auto& pv : sys.interacting_pairs()) contacts += pv.touching ? 1 : 0;
  const std::size_t n = sys.particles().size();
  nlohmann::json j = {{"scene", scene_name}, {"particles", n}, {"steps", steps}, {"threads", threads},
                      {"wall_seconds", wall}, {"particle_steps_per_second", double(n) * double(steps) / wall},
                      {"pairs", sys.pair_count()}, {"rebuilds", sys.rebuild_count() - rebuilds0},
                      {"bonds", setup.bonds}, {"breaks", sys.break_log().size()}, {"time_step", setup.time_step},
                      {"contacts", contacts}, {"thread_policy", policy}, {"threads_used", used},
                      {"background_load", background_load ? (load_after_warmup ? "after warm-up" : "from the start") : "none"}, {"kernel_isa", isa},
                      {"stepping", region_per_step ? "step" : "run_while"},
                      {"order", sample_file.empty() ? "cut_sample" : file_order ? "file" : "spatial"},
                      {"median_step_seconds", median_step},
                      {"particle_steps_per_second_at_median_step", median_step > 0.0 ? double(n) / median_step : 0.0},
                      {"stalled_steps", stalls}, {"stalled_seconds", stalled},
                      {"rebuild_steps", rebuild_steps}, {"rebuild_step_seconds", rebuild_seconds}};
  std::string phase_table;
  if (phase_times) {
    // microseconds per timed step, per thread and phase
    const dem::PhaseTimes pt = sys.phase_times();
    nlohmann::json rows = nlohmann::json::array();
    phase_table = "us per step";
    for (int k = 0; k < dem::kPassPhases; ++k) phase_table += std::string(" | ") + dem::pass_phase_name(dem::PassPhase(k));
    phase_table += "\n";
    for (std::size_t t = 0; t < pt.seconds.size(); ++t) {
      nlohmann::json row = {{"thread", t}};
      char buf[64];
      std::snprintf(buf, sizeof buf, "thread %zu", t);
      phase_table += buf;
      for (int k = 0; k < dem::kPassPhases; ++k) {
        const double us = pt.passes ? pt.seconds[t][std::size_t(k)] / double(pt.passes) * 1e6 : 0.0;
        row[dem::pass_phase_name(dem::PassPhase(k))] = us;
        std::snprintf(buf, sizeof buf, " | %.1f", us);
        phase_table += buf;
      }
      phase_table += "\n";
      rows.push_back(row);
    }
    j["phase_us_per_step"] = rows;
    j["phase_passes"] = pt.passes;
  }
  if (as_json) std::printf("%s\n", j.dump().c_str());
  else std::printf("%s: %zu particles x %lld steps, %d threads, %s kernel, %s: %.3f s, %.3g particle-steps/s "
                   "(median step %.1f us: %.3g; %lld rebuild steps, %.1f ms; %lld stalled steps, %.1f ms)\n%s",
                   scene_name.c_str(), n, steps, threads, isa.c_str(),
                   region_per_step ? "a region per step" : "one region (run_while)", wall, double(n) * double(steps) / wall,
                   median_step * 1e6, median_step > 0.0 ? double(n) / median_step : 0.0, rebuild_steps,
                   rebuild_seconds * 1e3, stalls, stalled * 1e3, phase_table.c_str());
  return 0;
}
