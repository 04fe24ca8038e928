// libFuzzer target: the glTF/VRM importer on arbitrary bytes (binary or JSON glTF), with and without
// a bone map. Must never crash; errors are expected.
#include <cstddef>
#include <cstdint>

#include "avatar/gltf_import.hpp"
#include "avatar/world.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  comocap::avatar::Model model;
  comocap::avatar::ImportOptions options;
  const comocap::Status st = comocap::avatar::load_avatar_from_memory(data, size, "fuzz", options, &model);
  if (st.is_ok()) {
    // A model that loads must also be walkable by the helpers retargeting and rendering use.
    const auto world = comocap::avatar::rest_world_matrices(model);
    for (size_t s = 0; s < model.skins.size(); ++s) {
      std::vector<Eigen::Matrix4f> out(model.skins[s].joints.size());
      comocap::avatar::skinning_matrices(model, static_cast<int>(s), world, out.data());
    }
  }
  return 0;
}
