// libFuzzer target: the glTF/VRM importer on arbitrary bytes (binary or JSON glTF), byte-level
// mutations. Must never crash; errors are expected; a model that loads must give finite matrices
// (avatar_checks.hpp). fuzz_gltf_structure.cpp drives the same checks with structural mutations.
#include "avatar_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  comocap::fuzz::check_avatar_bytes(data, size);
  return 0;
}
