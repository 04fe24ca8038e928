// What the avatar fuzz targets check on every input: the importer never crashes, and a model it
// accepts gives finite rest world and skinning matrices, and finite retargeted matrices, in the
// helpers retargeting and rendering use. A non-finite matrix aborts (a finding).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

#include "avatar/gltf_import.hpp"
#include "avatar/world.hpp"
#include "retarget/avatar_retargeter.hpp"

namespace comocap::fuzz {

inline void check_avatar_bytes(const uint8_t* data, size_t size) {
  avatar::Model model;
  const Status st = avatar::load_avatar_from_memory(data, size, "fuzz", avatar::ImportOptions(), &model);
  if (!st.is_ok()) return;
  const avatar::Matrix4dVector world = avatar::rest_world_matrices(model);
  for (const Eigen::Matrix4d& w : world)
    if (!w.allFinite()) std::abort();
  for (size_t s = 0; s < model.skins.size(); ++s) {
    std::vector<Eigen::Matrix4f> out(model.skins[s].joints.size());
    avatar::skinning_matrices(model, static_cast<int>(s), world, out.data());
    for (const Eigen::Matrix4f& m : out)
      if (!m.allFinite()) std::abort();
  }
  std::unique_ptr<retarget::AvatarRetargeter> r;
  if (!retarget::AvatarRetargeter::create(model, &r).is_ok()) return;
  r->update_skinning();
  for (size_t n = 0; n < r->node_count(); ++n)
    if (!r->world_matrix(n).allFinite()) std::abort();
  for (size_t s = 0; s < r->skin_count(); ++s)
    for (const Eigen::Matrix4f& m : r->skinning(s))
      if (!m.allFinite()) std::abort();
}

}  // namespace comocap::fuzz
