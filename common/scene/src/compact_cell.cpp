// The volume element: samples prepared like crushing replicas, randomly oriented, inserted
// at random without overlap in a periodic cube (docs/COMPACTION.md, "Volume element").
#include "powdem/scene/compact_cell.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <stdexcept>
#include "powdem/scene/geometry.hpp"
#include "powdem/scene/random.hpp"

namespace powdem::scene {

using dem::Vec3;

namespace {

// Uniform random rotation (Shoemake 1992, "Uniform random rotations", Graphics Gems III).
Eigen::Quaterniond random_rotation(Rng& rng) {
  const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  return Eigen::Quaterniond(b * std::cos(2.0 * dem::pi * u3), a * std::sin(2.0 * dem::pi * u2),
                            a * std::cos(2.0 * dem::pi * u2), b * std::sin(2.0 * dem::pi * u3));
}

double wrap(double v, double L) {
  v -= L * std::floor(v / L);
  return v >= L ? 0.0 : v;  // floor can round a tiny negative v up to L
}

}  // namespace

void VolumeElement::place() {
  for (std::size_t k = 0; k < samples(); ++k) {
    const Eigen::Matrix3d R = orientation[k].toRotationMatrix();
    for (std::uint32_t i = first[k]; i < first[k + 1]; ++i) {
      Vec3 p = centre[k] + R * body[i];
      for (int a = 0; a < 3; ++a) p[a] = wrap(p[a], box[a]);
      x[i] = p;
    }
  }
}

VolumeElement make_volume_element(const CompactSpec& spec, const Packing& packing) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = spec.compact.samples;
  if (n < 1) throw std::invalid_argument("compact.samples must be >= 1");
  const bool aggregate = spec.bond_state == BondState::Aggregate;

  // Each sample as a crushing replica of its own seed (independent: parallel over samples;
  // the engine's own parallel regions then run on one thread each, and the result does not
  // depend on the thread count).
  std::vector<Preparation> prep(n);
  std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1)
  for (int k = 0; k < n; ++k) {
    try {
      const Sample cut = cut_sample(packing, spec.particles, sample_seed(spec.seed, k), spec.diameter);
      prep[k] = aggregate ? prepare_aggregate(cut, spec.material)
                          : prepare_agglomerate(cut, spec.material, spec.numerics);
    } catch (...) {
#pragma omp critical(powdem_compact_prep)
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);

  VolumeElement ve;
  std::vector<double> mass;
  double density_sum = 0.0, a_sum = 0.0, shrink_sum = 0.0;
  std::size_t contacts = 0;
  for (int k = 0; k < n; ++k) {
    Sample& s = prep[k].sample;
    // Centre of mass (radii differ by +-5 %: not the plain centroid).
    Vec3 com = Vec3::Zero();
    double M = 0.0;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const double m = s.r[i] * s.r[i] * s.r[i];
      com += m * s.x[i];
      M += m;
    }
    com /= M;
    ve.first.push_back(std::uint32_t(ve.x.size()));
    double Rb = 0.0;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const Vec3 q = s.x[i] - com;
      ve.body.push_back(q);
      ve.x.push_back(q);
      ve.r.push_back(s.r[i]);
      ve.sample.push_back(std::uint32_t(k));
      ve.solid_volume += 4.0 / 3.0 * dem::pi * s.r[i] * s.r[i] * s.r[i];
      Rb = std::max(Rb, q.norm() + s.r[i]);
    }
    ve.bounding_radius.push_back(Rb);
    density_sum += internal_density(s);
    a_sum += prep[k].mean_a_star;
    shrink_sum += prep[k].shrink;
    ve.all_relaxed = ve.all_relaxed && prep[k].relaxed;
    ve.relax_steps += prep[k].relax_steps;
    // Touching pairs (overlap > 0): what the engine counts as contacts and bonds.
    const std::size_t c = near_pairs(s.x, s.r, 0.0).size();
    contacts += c;
  }
  ve.first.push_back(std::uint32_t(ve.x.size()));
  ve.intra_pairs = contacts;
  ve.internal_density = density_sum / n;
  ve.mean_a_star = aggregate ? a_sum / n : 0.0;
  ve.mean_shrink = shrink_sum / n;
  ve.coordination = ve.x.empty() ? 0.0 : 2.0 * double(contacts) / double(ve.x.size());
  double dsum = 0.0;
  for (double r : ve.r) dsum += 2.0 * r;
  ve.mean_diameter = dsum / double(ve.r.size());

  // The cell at the packing density must hold every sample clear of its own image.
  const double Rb_max = *std::max_element(ve.bounding_radius.begin(), ve.bounding_radius.end());
  const double L_pack = std::cbrt(ve.solid_volume / spec.compact.packing_density);
  if (L_pack < 2.0 * Rb_max + ve.mean_diameter)
    throw std::invalid_argument("compaction cell of " + std::to_string(n) + " samples at density " +
                                std::to_string(spec.compact.packing_density) + " is " +
                                std::to_string(L_pack / ve.mean_diameter) +
                                " diameters wide, less than a sample and its periodic image need (" +
                                std::to_string((2.0 * Rb_max + ve.mean_diameter) / ve.mean_diameter) +
                                "): use more samples");

  // Random sequential insertion of the bounding spheres (minimum image), each sample with a
  // uniform random orientation.
  const double L = std::cbrt(ve.solid_volume / spec.compact.numerics.initial_density);
  ve.box = Vec3::Constant(L);
  Rng rng(spec.seed ^ 0x7061636b696e6721ull);
  for (int k = 0; k < n; ++k) {
    bool placed = false;
    for (int attempt = 0; attempt < 200000 && !placed; ++attempt) {
      const Vec3 c(rng.uniform() * L, rng.uniform() * L, rng.uniform() * L);
      bool ok = true;
      for (int j = 0; j < k && ok; ++j) {
        Vec3 d = ve.centre[j] - c;
        for (int a = 0; a < 3; ++a) d[a] -= L * std::round(d[a] / L);
        const double rr = ve.bounding_radius[j] + ve.bounding_radius[k];
        ok = d.squaredNorm() >= rr * rr;
      }
      if (!ok) continue;
      ve.centre.push_back(c);
      placed = true;
    }
    if (!placed)
      throw std::runtime_error("volume element: could not insert sample " + std::to_string(k) +
                               " at initial density " + std::to_string(spec.compact.numerics.initial_density) +
                               " (lower compact.numerics.initial_density)");
    ve.orientation.push_back(random_rotation(rng));
  }
  ve.place();
  ve.prep_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ve;
}

}  // namespace powdem::scene
