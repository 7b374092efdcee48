// The compaction's runner (test "compact", docs/TEST_TYPES.md, docs/COMPACTION.md): a JSON
// spec through io::run_replica gives a result that matches result.schema.json, a curve.csv
// with the documented columns that agrees with the result block, snapshots at the asked
// densities and at the end, progress up to the cell's final strain, and the same curve
// bit for bit from the same spec.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>
#include "powdem/io/curve_csv.hpp"
#include "powdem/io/replica.hpp"
#include "powdem/io/spec.hpp"
#include "regression_fixture.hpp"

using namespace powdem;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST(CompactRunner, ResultCurveAndSnapshotsAgree) {
  const fs::path dir = fs::temp_directory_path() / ("powdem-compact-runner-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  json spec = regression::compact_spec_json(8, 100, 0.45);
  spec["compact"]["snapshot_densities"] = {0.4};
  double last_strain = 0.0, strain_max = 0.0;
  long long calls = 0;
  const auto out = io::run_replica(spec, {dir.string(), 1}, [&](const io::ReplicaProgress& p) {
    last_strain = p.strain;
    strain_max = p.strain_max;
    ++calls;
    return true;
  });
  const json& r = out.result;
  EXPECT_EQ(io::check_result(r), "") << r.dump(2);
  ASSERT_EQ(r.at("test"), "compact");
  const json& c = r.at("compact");
  EXPECT_EQ(c.at("samples"), 8);
  EXPECT_EQ(c.at("particles"), 800);
  EXPECT_EQ(r.at("particles"), 100);  // the core's particles: per sample, as in the spec
  std::printf("[measured] compact runner 8x100 agglomerate 100 nm to 0.45: density %.4f -> %.4f, axial %.4g MPa, "
              "ratio %.3f, CV %.3f -> %.3f, energy ratio mean %.3g, steps %lld\n",
              c["initial_density"].get<double>(), c["final_density"].get<double>(),
              c["stress_axial"].get<double>() * 1e-6, c["lateral_ratio"].get<double>(),
              c["heterogeneity"]["cv_start"].get<double>(), c["heterogeneity"]["cv_end"].get<double>(),
              r["quasi_static"]["energy_ratio_mean"].get<double>(), r["steps"].get<long long>());

  // curve.csv: the documented columns, curve_points rows, the block's numbers at its end.
  EXPECT_EQ(slurp(dir / "curve.csv"), out.curve_csv);
  const io::CurveTable t = io::parse_curve_csv(out.curve_csv, "curve.csv");
  const std::vector<std::string> names = {"relative_density", "strain", "stress_axial", "stress_lateral",
                                          "coordination", "coordination_between", "breaks_tensile", "breaks_shear",
                                          "energy_ratio", "force_imbalance", "max_overlap", "step", "heterogeneity",
                                          "lateral_ratio"};
  EXPECT_EQ(t.names, names);
  const auto& rho = t.columns[t.index_of("relative_density")];
  const auto& strain = t.columns[t.index_of("strain")];
  ASSERT_EQ(rho.size(), 50u);
  const double rho0 = c.at("initial_density").get<double>();
  // Closed die: the density is the packed density over the remaining height, rho0 / (1 - strain).
  for (std::size_t k = 0; k < rho.size(); ++k) EXPECT_NEAR(rho[k], rho0 / (1.0 - strain[k]), 1e-9) << k;
  EXPECT_DOUBLE_EQ(c.at("final_density").get<double>(), rho.back());
  EXPECT_DOUBLE_EQ(c.at("stress_axial").get<double>(), t.columns[t.index_of("stress_axial")].back());
  EXPECT_DOUBLE_EQ(c.at("stress_lateral").get<double>(), t.columns[t.index_of("stress_lateral")].back());
  EXPECT_FALSE(c.contains("stress_at_050"));  // 0.5 not reached
  EXPECT_EQ(r.at("quasi_static").at("ok"), r["quasi_static"]["energy_ratio_mean"].get<double>() <= 0.02);
  // The heterogeneity column ends at the block's end value; the cell grows more uniform.
  const auto& cv = t.columns[t.index_of("heterogeneity")];
  EXPECT_DOUBLE_EQ(cv.back(), c["heterogeneity"]["cv_end"].get<double>());
  EXPECT_LT(cv.back(), c["heterogeneity"]["cv_start"].get<double>());

  // Snapshots: at 0.4 and at the end, the whole volume element in each VTK file.
  for (const char* f : {"snapshot-rho0.4000.vtp", "section-rho0.4000.png", "snapshot-final.vtp", "section-final.png"}) {
    ASSERT_TRUE(fs::exists(dir / f)) << f;
    EXPECT_GT(fs::file_size(dir / f), 100u) << f;
  }
  EXPECT_NE(slurp(dir / "snapshot-final.vtp").find("NumberOfPoints=\"800\""), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "result.json"));

  // Progress: the axial strain of the cell, up to 1 - rho0 / rho_final.
  EXPECT_GT(calls, 10);
  EXPECT_NEAR(strain_max, 1.0 - rho0 / 0.45, 1e-12);
  EXPECT_GT(last_strain, 0.9 * strain_max);
  EXPECT_LE(last_strain, strain_max + 1e-9);
  fs::remove_all(dir);
}

TEST(CompactRunner, SameSpecSameCurve) {
  // A tiny cell (4 samples of 50, density 0.2 -> 0.3): the same curve bit for bit.
  json spec = regression::compact_spec_json(4, 50, 0.3);
  spec["compact"]["packing_density"] = 0.2;
  const auto a = io::run_replica(spec, {});
  const auto b = io::run_replica(spec, {});
  EXPECT_EQ(a.curve_csv, b.curve_csv);
  EXPECT_EQ(a.result.at("compact").at("stress_axial"), b.result.at("compact").at("stress_axial"));
  EXPECT_EQ(io::check_result(a.result), "");
}

TEST(CompactRunner, BadSpecsNameTheField) {
  auto error_of = [](const json& spec) -> std::string {
    try {
      io::run_replica(spec, {});
    } catch (const io::SpecError& e) {
      return e.what();
    }
    return "no error";
  };
  json spec = regression::compact_spec_json(1, 100, 0.45);  // one sample would touch its own periodic image
  EXPECT_EQ(error_of(spec), "/compact/samples: must be >= 2 (minimum), got 1");
  spec = regression::compact_spec_json(8, 100, 0.45);
  spec["compact"]["final_density"] = 0.2;
  EXPECT_NE(error_of(spec).find("/compact/final_density"), std::string::npos);
}
