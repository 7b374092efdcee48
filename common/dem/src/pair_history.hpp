#pragma once
// What a pair remembers from one step to the next, as a structure of arrays aligned with
// the pair list and keyed by the pair (lower id, higher id). Every field is listed once,
// in for_each_field; push, carry across a rebuild and the state changes of a bridge go
// through the operations below instead of field-by-field copies.
#include <cstdint>
#include <vector>
#include "powdem/dem/contact_laws.hpp"

namespace powdem::dem {

// Room for n elements, and a quarter more when the vector must grow for them. The pair
// list grows by a few pairs from one build to the next (20795, 20949, 20902, 20906 on the
// shared agglomerate): reserving exactly n reallocated at most builds, and a fresh
// allocation of a few MB faults its pages in one by one (~1 us each on this VM): 1-3 ms of
// a ~3 ms rebuild (issue 12, docs/BENCHMARKS.md).
template <class Vector>
void reserve_room(Vector& v, std::size_t n) {
  if (v.capacity() < n) v.reserve(n + n / 4);
}

struct PairHistory {
  // The arrays as raw pointers, for the force kernel: the compiler keeps them in registers
  // (a std::vector's data pointer must be reloaded after every byte store). The state
  // changes a kernel makes go through here.
  struct View {
    Vec3* __restrict tangential;
    // Where a walk without bonds writes the springs it advances (tangential_next below; the
    // bonded kernels advance every field in place, and this is null).
    Vec3* __restrict tangential_out;
    BridgeState* __restrict bridge;      // the bridge fields: null without bonds
    double* __restrict ref_distance;
    Vec3* __restrict bending;
    double* __restrict twisting;

    // The elastic history (springs and rotations) back to zero.
    void clear_springs(std::size_t k) const {
      tangential[k].setZero();
      bending[k].setZero();
      twisting[k] = 0.0;
    }
    // A resumed contact on a broken bridge opened again (Resumed -> Broken).
    void separate(std::size_t k) const {
      bridge[k] = BridgeState::Broken;
      clear_springs(k);
    }
  };

  // Mindlin contact: elastic tangential force on i; intact bridge: tangential displacement u_T.
  std::vector<Vec3> tangential;
  // Bridge fields, kept only with Physics::bonds.
  std::vector<BridgeState> bridge;
  std::vector<double> ref_distance;  // intact: centre distance at formation; broken: at the break
  std::vector<Vec3> bending;         // accumulated bending rotation theta_T (i relative to j)
  std::vector<double> twisting;      // accumulated twisting rotation theta_N
  bool bonds = false;
  // Without bonds, the springs a force pass writes: it reads the step's springs from
  // `tangential` and writes the advanced ones here, then the two are swapped (swap_springs).
  // Until the swap the step's springs are intact, so a two-thread step can walk its pairs
  // before it knows whether it must rebuild the list, and walk again from the same state in
  // the rare step that must (forces.cpp, force_pass). Scratch: not a field of the history
  // (not carried, saved or restored), sized by size_springs_out.
  std::vector<Vec3> tangential_next;

  // f(member pointer) for every field this history holds.
  template <class F>
  void for_each_field(F&& f) const {
    f(&PairHistory::tangential);
    if (bonds) {
      f(&PairHistory::bridge);
      f(&PairHistory::ref_distance);
      f(&PairHistory::bending);
      f(&PairHistory::twisting);
    }
  }

  std::size_t size() const { return tangential.size(); }
  // No pairs; the arrays keep their memory.
  void clear() {
    for_each_field([&](auto field) { (this->*field).clear(); });
  }
  void reserve(std::size_t n) {  // (with room: reserve_room)
    for_each_field([&](auto field) { reserve_room(this->*field, n); });
  }
  // A pair seen for the first time: no history, no bridge.
  void push_new() {
    for_each_field([&](auto field) {
      auto& v = this->*field;
      v.push_back(none(v));
    });
  }
  // Pair k of `old`, carried across a neighbour rebuild.
  void push_from(const PairHistory& old, std::size_t k) {
    for_each_field([&](auto field) { (this->*field).push_back((old.*field)[k]); });
  }

  View view() {
    return {tangential.data(), bonds ? nullptr : tangential_next.data(), bonds ? bridge.data() : nullptr,
            bonds ? ref_distance.data() : nullptr, bonds ? bending.data() : nullptr,
            bonds ? twisting.data() : nullptr};
  }
  // Without bonds: tangential_next as long as the list (before a force pass's walk, and
  // after a rebuild in it). Its values are never read before the walk writes them.
  void size_springs_out() {
    if (bonds) return;
    reserve_room(tangential_next, tangential.size());
    tangential_next.resize(tangential.size());
  }
  // Without bonds, after a force pass's walk: its springs become the history.
  void swap_springs() {
    if (!bonds) tangential.swap(tangential_next);
  }
  bool bonded(std::size_t k) const { return bonds && bridge[k] != BridgeState::None; }
  // A stress-free intact bridge at centre distance d.
  void form_bridge(std::size_t k, double d) {
    bridge[k] = BridgeState::Intact;
    ref_distance[k] = d;
    clear_springs(k);
  }
  // Broken at centre distance d: carries nothing from this step on (Eq. 8 from d).
  void break_bridge(std::size_t k, double d) {
    bridge[k] = BridgeState::Broken;
    ref_distance[k] = d;
    clear_springs(k);
  }
  // The elastic history (springs and rotations) back to zero.
  void clear_springs(std::size_t k) { view().clear_springs(k); }

 private:
  static Vec3 none(const std::vector<Vec3>&) { return Vec3::Zero(); }
  static double none(const std::vector<double>&) { return 0.0; }
  static BridgeState none(const std::vector<BridgeState>&) { return BridgeState::None; }
};

}  // namespace powdem::dem
