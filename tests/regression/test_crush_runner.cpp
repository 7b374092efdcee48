// The replica runner: thread-count determinism, and failures reported as the right error.
#include <gtest/gtest.h>

#include <cstdlib>
#include <omp.h>
#include "powdem/dem/system.hpp"
#include "powdem/io/replica.hpp"
#include "powdem/io/spec.hpp"
#include "regression_fixture.hpp"

using namespace powdem;
using nlohmann::json;
using regression::crush_spec;
using regression::packing;

namespace {

json replica_json() {
  // run_replica reads its packing from $POWDEM_CACHE: the test packing (same spec).
  ::setenv("POWDEM_CACHE", regression::cache_dir().c_str(), 1);
  return json{{"test", "crush"},
              {"bond_state", "agglomerate"},
              {"diameter", 1e-7},
              {"particles", 500},
              {"seed", regression::kSeed},
              {"crush", {{"strain_max", 0.03}}},
              {"sample", {{"packing_particles", regression::kPackingParticles}}}};
}

std::string run_error(const json& spec) {
  try {
    io::run_replica(spec, {});
  } catch (const io::SpecError& e) {
    return std::string("SpecError: ") + e.what();
  } catch (const io::RunError& e) {
    return std::string("RunError: ") + e.what();
  }
  return "no error";
}

}  // namespace

TEST(CrushDeterminism, OneAndTwoThreadsGiveIdenticalResults) {
  // An aggregate (bridges, breaks and contacts all summed) to 0.015: the first breaks.
  auto spec = crush_spec(scene::BondState::Aggregate, 100e-9);
  spec.crush.strain_max = 0.015;
  omp_set_num_threads(1);
  const auto a = scene::crush_replica(spec, packing());
  omp_set_num_threads(2);
  const auto b = scene::crush_replica(spec, packing());
  omp_set_num_threads(1);
  regression::summary("determinism, 1 thread", a);
  EXPECT_EQ(a.strength, b.strength);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.breaks_tensile, b.breaks_tensile);
  EXPECT_EQ(a.breaks_shear, b.breaks_shear);
  ASSERT_EQ(a.curve.size(), b.curve.size());
  for (std::size_t i = 0; i < a.curve.size(); ++i) ASSERT_EQ(a.curve[i].stress, b.curve[i].stress) << i;
}

// The same spec gives the same result on one thread with the CPU's kernel and on two with
// the baseline one, and each result names the kernel and thread count that produced its
// speed figures (result.engine).
TEST(CrushRunner, SameSpecSameResultOnAnyKernelAndThreadCountAndTheResultSaysWhich) {
  const json spec = replica_json();
  const dem::KernelIsa isa = dem::kernel_isa();
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const auto a = io::run_replica(spec, {});
  omp_set_num_threads(2);
  dem::set_kernel_isa(dem::KernelIsa::Generic);
  const auto b = io::run_replica(spec, {});
  dem::set_kernel_isa(isa);
  omp_set_num_threads(threads);
  EXPECT_EQ(a.result.at("crush").at("strength").get<double>(), b.result.at("crush").at("strength").get<double>());
  EXPECT_EQ(a.result.at("test"), "crush");
  EXPECT_EQ(a.curve_csv, b.curve_csv);
  EXPECT_EQ(a.result.at("engine"), json({{"kernel", dem::kernel_isa_name(isa)}, {"threads", 1}}));
  EXPECT_EQ(b.result.at("engine"), json({{"kernel", "generic"}, {"threads", 2}}));
  EXPECT_EQ(io::check_result(a.result), "") << a.result.dump(2);
  EXPECT_EQ(io::check_result(b.result), "") << b.result.dump(2);
}

TEST(CrushRunner, BadSpecNamesTheField) {
  json spec = replica_json();
  spec["particles"] = -5;
  std::string e = run_error(spec);
  EXPECT_NE(e.find("SpecError"), std::string::npos) << e;
  EXPECT_NE(e.find("particles"), std::string::npos) << e;

  spec = replica_json();
  spec["material"] = {{"gamma", "one"}};
  e = run_error(spec);
  EXPECT_NE(e.find("SpecError"), std::string::npos) << e;
  EXPECT_NE(e.find("gamma"), std::string::npos) << e;

  spec = replica_json();
  spec.erase("bond_state");
  e = run_error(spec);
  EXPECT_NE(e.find("SpecError"), std::string::npos) << e;
  EXPECT_NE(e.find("bond_state"), std::string::npos) << e;

  // More particles than the packing holds: a cross-field rule.
  spec = replica_json();
  spec["particles"] = 5000;
  e = run_error(spec);
  EXPECT_NE(e.find("SpecError"), std::string::npos) << e;
  EXPECT_NE(e.find("particles"), std::string::npos) << e;

  // dt_safety beyond the schema's maximum (1) is a spec error, before any step is run.
  spec = replica_json();
  spec["numerics"] = {{"dt_safety", 5}};
  e = run_error(spec);
  EXPECT_NE(e.find("SpecError"), std::string::npos) << e;
  EXPECT_NE(e.find("dt_safety"), std::string::npos) << e;
}

TEST(CrushRunner, UnstableNumericsIsANumericalRunError) {
  // The engine itself, given dt_safety 5 (the schema forbids it), stops with a
  // NumericalError rather than returning garbage ...
  auto spec = crush_spec(scene::BondState::Agglomerate, 100e-9);
  spec.crush.strain_max = 0.03;
  spec.numerics.dt_safety = 5.0;
  EXPECT_THROW(scene::crush_replica(spec, packing()), dem::NumericalError);
  // ... and through the runner, with the largest time step the schema allows and a fast
  // platen, the failure is a RunError that says "numerical".
  json j = replica_json();
  j["numerics"] = {{"dt_safety", 1.0}};
  j["crush"]["numerics"] = {{"loading_rate", 0.1}};
  const std::string e = run_error(j);
  EXPECT_NE(e.find("RunError"), std::string::npos) << e;
  EXPECT_NE(e.find("numerical"), std::string::npos) << e;
}
