#pragma once
// Checkpoint pieces the scenes share (internal to powdem_scene): the prepared sample and
// the volume element as bytes, field by field (dem/bytes.hpp).
#include "powdem/dem/bytes.hpp"
#include "powdem/scene/compact_cell.hpp"
#include "powdem/scene/sample.hpp"

namespace powdem::scene::detail {

void save_preparation(dem::ByteWriter& w, const Preparation& p);
void restore_preparation(dem::ByteReader& r, Preparation& p);
void save_volume_element(dem::ByteWriter& w, const VolumeElement& ve);
void restore_volume_element(dem::ByteReader& r, VolumeElement& ve);
void save_pack_stats(dem::ByteWriter& w, const PackStats& s);
void restore_pack_stats(dem::ByteReader& r, PackStats& s);

}  // namespace powdem::scene::detail
