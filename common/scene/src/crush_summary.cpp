#include "powdem/scene/crush_summary.hpp"

#include <algorithm>
#include "powdem/analysis/behaviour.hpp"
#include "powdem/analysis/loading_branch.hpp"
#include "powdem/analysis/strength.hpp"
#include "powdem/scene/loading.hpp"

namespace powdem::scene {

analysis::FragmentStats final_fragments(const dem::System& sys, bool bonded) {
  std::vector<analysis::Edge> edges;
  for (const auto& pv : sys.interacting_pairs()) {
    const bool link = bonded ? pv.state == dem::BridgeState::Intact : pv.touching;
    if (link) edges.emplace_back(pv.a, pv.b);
  }
  const std::size_t n = sys.particles().size();
  return analysis::find_fragments(n, edges, std::max<std::size_t>(2, n / 20));
}

void summarise_crush(CrushResult& r, const SummaryInputs& in) {
  std::vector<double> strain, stress, breaks, imbalance, energy_ratio;
  for (const auto& p : r.curve) {
    strain.push_back(p.strain);
    stress.push_back(p.stress);
    breaks.push_back(p.breaks_tensile + p.breaks_shear);
    imbalance.push_back(p.force_imbalance);
    energy_ratio.push_back(p.energy_ratio);
    r.breaks_tensile += p.breaks_tensile;
    r.breaks_shear += p.breaks_shear;
  }
  const auto st = analysis::analyse_strength(strain, stress, breaks);
  r.max_stress = st.max_stress;
  r.strain_at_max = st.strain_at_max;
  analysis::BehaviourInput bi;
  bi.bonded = in.bonded;
  bi.strain = strain;
  bi.stress = stress;
  bi.breaks = std::move(breaks);
  bi.fragments = r.fragments;
  r.behaviour_details = analysis::classify_behaviour(bi);
  r.behaviour = r.behaviour_details.kind;
  // MODEL.md: the maximum stress, except for plastic aggregates: the first clear drop.
  if (r.behaviour == analysis::Behaviour::plastic && st.drop_found) {
    r.first_drop = true;
    r.strength = st.strength;
    r.strain_at_strength = st.strength_strain;
  } else {
    r.strength = st.max_stress;
    r.strain_at_strength = st.strain_at_max;
  }

  analysis::LoadingBranchInput lb;
  lb.strain = strain;
  lb.stress = stress;
  lb.force_imbalance = imbalance;
  lb.energy_ratio = energy_ratio;
  lb.strain_from = 0.01;
  lb.strain_to = r.strain_at_strength;
  lb.stress_floor = 0.1 * r.strength;
  const auto q = analysis::loading_branch_stats(lb);
  r.max_energy_ratio = q.max_energy_ratio;
  r.mean_force_imbalance = q.mean_force_imbalance;
  r.max_force_imbalance = q.max_force_imbalance;
  r.quasi_static = r.mean_force_imbalance <= in.imbalance_max;
  if (r.strength > 0.0) r.inertial_number = in.strain_rate * inertial_time(in.diameter, in.density, r.strength);
}

}  // namespace powdem::scene
