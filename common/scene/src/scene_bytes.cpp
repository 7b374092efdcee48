#include "scene_bytes.hpp"

namespace powdem::scene::detail {

void save_preparation(dem::ByteWriter& w, const Preparation& p) {
  w.put_vector(p.sample.x);
  w.put_vector(p.sample.r);
  w.put(p.shrink);
  w.put(p.relax_steps);
  w.put<std::uint8_t>(p.relaxed);
  w.put(p.relax_ratio);
  w.put(p.mean_a_star);
  w.put(p.overlaps_limited);
  w.put(p.initial_max_overlap);
}

void restore_preparation(dem::ByteReader& r, Preparation& p) {
  r.get_vector(p.sample.x);
  r.get_vector(p.sample.r);
  if (p.sample.x.size() != p.sample.r.size()) r.fail("prepared sample with unequal position and radius counts");
  r.get(p.shrink);
  r.get(p.relax_steps);
  p.relaxed = r.get<std::uint8_t>() != 0;
  r.get(p.relax_ratio);
  r.get(p.mean_a_star);
  r.get(p.overlaps_limited);
  r.get(p.initial_max_overlap);
}

void save_volume_element(dem::ByteWriter& w, const VolumeElement& ve) {
  w.put(ve.box);
  w.put_vector(ve.x);
  w.put_vector(ve.r);
  w.put_vector(ve.sample);
  w.put_vector(ve.first);
  w.put_vector(ve.body);
  w.put_vector(ve.centre);
  std::vector<double> q;
  for (const auto& o : ve.orientation)
    for (double c : {o.w(), o.x(), o.y(), o.z()}) q.push_back(c);
  w.put_vector(q);
  w.put_vector(ve.bounding_radius);
  for (double v : {ve.solid_volume, ve.internal_density, ve.coordination, ve.mean_diameter, ve.mean_a_star,
                   ve.mean_shrink, ve.prep_seconds})
    w.put(v);
  w.put<std::uint8_t>(ve.all_relaxed);
  w.put(ve.relax_steps);
  w.put<std::uint64_t>(ve.intra_pairs);
}

void restore_volume_element(dem::ByteReader& r, VolumeElement& ve) {
  r.get(ve.box);
  r.get_vector(ve.x);
  r.get_vector(ve.r);
  r.get_vector(ve.sample);
  r.get_vector(ve.first);
  r.get_vector(ve.body);
  r.get_vector(ve.centre);
  std::vector<double> q;
  r.get_vector(q);
  const std::size_t n = ve.x.size();
  if (ve.r.size() != n || ve.sample.size() != n || ve.body.size() != n || ve.first.empty() || ve.first.back() != n ||
      ve.centre.size() + 1 != ve.first.size() || q.size() != 4 * ve.centre.size())
    r.fail("volume element with inconsistent sizes");
  ve.orientation.clear();
  for (std::size_t k = 0; k < ve.centre.size(); ++k)
    ve.orientation.emplace_back(q[4 * k], q[4 * k + 1], q[4 * k + 2], q[4 * k + 3]);
  r.get_vector(ve.bounding_radius);
  for (double* v : {&ve.solid_volume, &ve.internal_density, &ve.coordination, &ve.mean_diameter, &ve.mean_a_star,
                    &ve.mean_shrink, &ve.prep_seconds})
    r.get(*v);
  ve.all_relaxed = r.get<std::uint8_t>() != 0;
  r.get(ve.relax_steps);
  ve.intra_pairs = std::size_t(r.get<std::uint64_t>());
}

void save_pack_stats(dem::ByteWriter& w, const PackStats& s) {
  for (double v : {s.target, s.density, s.time_step, s.pressure, s.max_overlap, s.opening, s.kinetic_energy, s.seconds})
    w.put(v);
  w.put<std::uint8_t>(s.jammed);
  w.put(s.steps);
  w.put(s.rebuilds);
}

void restore_pack_stats(dem::ByteReader& r, PackStats& s) {
  for (double* v : {&s.target, &s.density, &s.time_step, &s.pressure, &s.max_overlap, &s.opening, &s.kinetic_energy,
                    &s.seconds})
    r.get(*v);
  s.jammed = r.get<std::uint8_t>() != 0;
  r.get(s.steps);
  r.get(s.rebuilds);
}

}  // namespace powdem::scene::detail
