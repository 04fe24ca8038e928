// glTF/VRM import (see gltf_import.hpp). tinygltf parses the file; everything it hands back is
// validated here before it reaches avatar::Model: indices in range, accessors inside their buffers,
// finite numbers, an acyclic node graph, skins whose joints are in the scene, rest-pose matrices
// that are finite. Before tinygltf sees the bytes, check_gltf_bytes scans them (sizes, the GLB
// chunk table, the JSON's nesting and array sizes) without recursion: tinygltf's JSON parser
// recurses once per nesting level. Every walk of the node hierarchy here is iterative and linear.
#include "avatar/gltf_import.hpp"

#include <tiny_gltf.h>

#include <Eigen/QR>
#include <algorithm>
#include <cctype>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>

#include "avatar/world.hpp"
#include "core/limits.hpp"

namespace comocap::avatar {
namespace {

constexpr int kBoneCount = static_cast<int>(HumanBone::Count);

const char* const kBoneNames[kBoneCount] = {
    "hips",          "spine",         "chest",         "upperChest",    "neck",
    "head",          "leftShoulder",  "leftUpperArm",  "leftLowerArm",  "leftHand",
    "rightShoulder", "rightUpperArm", "rightLowerArm", "rightHand",     "leftUpperLeg",
    "leftLowerLeg",  "leftFoot",      "leftToes",      "rightUpperLeg", "rightLowerLeg",
    "rightFoot",     "rightToes"};

Status load_error(const std::string& source, const std::string& what) {
  return Status(COMOCAP_ERROR_AVATAR_LOAD, source + ": " + what);
}

bool finite(double v) { return std::isfinite(v); }

std::string node_label(const Model& m, int i) { return "node " + std::to_string(i) + " '" + m.nodes[i].name + "'"; }

// ---- the byte pre-scan ------------------------------------------------------------------------

// Top-level glTF arrays with their own limit; every other top-level array has kMaxGltfArrayEntries.
struct ArrayLimit {
  const char* key;
  int limit;
  const char* limit_name;
};
constexpr ArrayLimit kArrayLimits[] = {
    {"nodes", limits::kMaxGltfNodes, "limits::kMaxGltfNodes"},
    {"meshes", limits::kMaxGltfMeshes, "limits::kMaxGltfMeshes"},
    {"skins", limits::kMaxGltfSkins, "limits::kMaxGltfSkins"},
    {"accessors", limits::kMaxGltfAccessors, "limits::kMaxGltfAccessors"},
};
constexpr ArrayLimit kOtherArrays = {"", limits::kMaxGltfArrayEntries, "limits::kMaxGltfArrayEntries"};

const ArrayLimit& array_limit(const std::string& key) {
  for (const ArrayLimit& a : kArrayLimits)
    if (key == a.key) return a;
  return kOtherArrays;
}

// One pass over the bytes, no recursion, no allocation beyond the current top-level key: nesting
// depth of arrays and objects outside strings (a backslash escapes the next byte in a string) and,
// when `gltf`, the entries of each array that is a member of the root object.
Status scan_json(const char* text, size_t size, size_t offset, const std::string& name, comocap_result code, bool gltf) {
  auto refuse = [&](size_t at, const std::string& what) {
    return Status(code, name + ": byte offset " + std::to_string(offset + at) + ": " + what);
  };
  if (size > limits::kMaxGltfJsonBytes)
    return refuse(0, "the JSON is " + std::to_string(size) + " bytes, more than the limit of " +
                         std::to_string(limits::kMaxGltfJsonBytes) + " (limits::kMaxGltfJsonBytes)");
  int depth = 0;
  bool in_string = false, escaped = false;
  // Top-level member keys: the last string closed at depth 1 becomes the key at its ':'.
  bool capturing = false, plain = true;
  size_t string_start = 0;
  std::string last_string, key;
  const ArrayLimit* counting = nullptr;  // the top-level array being counted, at depth 2
  long long count = 0;
  bool expect_value = false;
  auto value_starts = [&](size_t at) -> Status {
    if (depth != 2 || counting == nullptr || !expect_value) return Status::ok();
    expect_value = false;
    if (++count > counting->limit)
      return refuse(at, "top-level array \"" + key + "\" has more than " + std::to_string(counting->limit) +
                            " entries (" + counting->limit_name + ")");
    return Status::ok();
  };
  for (size_t i = 0; i < size; ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
        plain = false;
      } else if (c == '"') {
        in_string = false;
        if (capturing) {
          // Keys with escapes are not matched here; the counts tinygltf returns are checked again.
          last_string = plain ? std::string(text + string_start, i - string_start) : std::string();
          capturing = false;
        }
      }
      continue;
    }
    switch (c) {
      case '"':
        COMOCAP_RETURN_IF_ERROR(value_starts(i));
        in_string = true;
        if (depth == 1 && gltf) {
          capturing = true;
          plain = true;
          string_start = i + 1;
        }
        break;
      case '[':
      case '{':
        COMOCAP_RETURN_IF_ERROR(value_starts(i));
        if (++depth > limits::kMaxJsonDepth)
          return refuse(i, "the JSON nests deeper than " + std::to_string(limits::kMaxJsonDepth) +
                               " levels of arrays and objects (limits::kMaxJsonDepth)");
        if (depth == 2 && c == '[' && gltf && !key.empty()) {
          counting = &array_limit(key);
          count = 0;
          expect_value = true;
        }
        break;
      case ']':
      case '}':
        if (depth > 0) --depth;
        if (depth < 2) counting = nullptr;
        break;
      case ':':
        if (depth == 1) key = last_string;
        break;
      case ',':
        if (depth == 2) expect_value = true;
        break;
      case ' ': case '\t': case '\n': case '\r':
        break;
      default:  // a number, true, false, null (or junk, which tinygltf reports)
        COMOCAP_RETURN_IF_ERROR(value_starts(i));
        break;
    }
  }
  return Status::ok();
}

uint32_t le32(const uint8_t* p) { return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24; }

std::string hex32(uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08x", v);
  return b;
}

// ---- accessors ------------------------------------------------------------------------------

// Reads accessor `index` as `width` doubles per element (normalised integers scaled to [0,1]).
Status read_accessor(const tinygltf::Model& g, int index, int width, const std::string& source,
                     const std::string& what, std::vector<double>* out) {
  if (index < 0 || index >= static_cast<int>(g.accessors.size()))
    return load_error(source, what + ": accessor " + std::to_string(index) + " does not exist");
  const tinygltf::Accessor& a = g.accessors[index];
  const std::string where = what + " (accessor " + std::to_string(index) + ")";
  const int components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
  const int component_size = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
  if (components != width || component_size <= 0)
    return load_error(source, where + ": has " + std::to_string(components) + " components of type " +
                                  std::to_string(a.componentType) + ", expected " + std::to_string(width));
  if (a.sparse.isSparse) return load_error(source, where + ": sparse accessors are not supported");
  if (a.count > limits::kMaxAccessorElements)
    return load_error(source, where + ": " + std::to_string(a.count) + " elements, more than the limit of " +
                                  std::to_string(limits::kMaxAccessorElements) + " (limits::kMaxAccessorElements)");
  if (a.count == 0 || a.bufferView < 0) {  // no view: all zeros per the spec
    out->assign(a.count * static_cast<size_t>(width), 0.0);
    return Status::ok();
  }
  if (a.bufferView >= static_cast<int>(g.bufferViews.size()))
    return load_error(source, where + ": buffer view " + std::to_string(a.bufferView) + " does not exist");
  const tinygltf::BufferView& v = g.bufferViews[a.bufferView];
  if (v.buffer < 0 || v.buffer >= static_cast<int>(g.buffers.size()))
    return load_error(source, where + ": buffer " + std::to_string(v.buffer) + " does not exist");
  const std::vector<unsigned char>& data = g.buffers[v.buffer].data;
  const size_t element = static_cast<size_t>(components) * component_size;
  const size_t stride = v.byteStride ? v.byteStride : element;
  if (stride < element) return load_error(source, where + ": byte stride smaller than an element");
  // Overflow-safe bounds: the view inside its buffer, the accessor's last element inside the view.
  if (v.byteOffset > data.size() || v.byteLength > data.size() - v.byteOffset)
    return load_error(source, where + ": buffer view runs past the end of its buffer (offset " +
                                  std::to_string(v.byteOffset) + ", length " + std::to_string(v.byteLength) +
                                  ", buffer " + std::to_string(data.size()) + " bytes)");
  const size_t count = a.count;
  const size_t available = a.byteOffset <= v.byteLength ? v.byteLength - a.byteOffset : 0;
  if (a.byteOffset > v.byteLength || available < element || (count - 1) > (available - element) / stride)
    return load_error(source, where + ": " + std::to_string(count) + " elements at offset " + std::to_string(a.byteOffset) +
                                  " run past the end of buffer view " + std::to_string(a.bufferView));
  out->assign(count * static_cast<size_t>(width), 0.0);
  const unsigned char* base = data.data() + v.byteOffset + a.byteOffset;
  for (size_t i = 0; i < count; ++i) {
    const unsigned char* p = base + i * stride;
    for (int c = 0; c < width; ++c) {
      const unsigned char* q = p + static_cast<size_t>(c) * component_size;
      double value = 0.0;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, q, 4); value = f; break; }
        case TINYGLTF_COMPONENT_TYPE_DOUBLE: { std::memcpy(&value, q, 8); break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: value = q[0]; if (a.normalized) value /= 255.0; break;
        case TINYGLTF_COMPONENT_TYPE_BYTE: value = static_cast<int8_t>(q[0]); if (a.normalized) value = std::max(value / 127.0, -1.0); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t s; std::memcpy(&s, q, 2); value = s; if (a.normalized) value /= 65535.0; break; }
        case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t s; std::memcpy(&s, q, 2); value = s; if (a.normalized) value = std::max(value / 32767.0, -1.0); break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t u; std::memcpy(&u, q, 4); value = u; break; }
        case TINYGLTF_COMPONENT_TYPE_INT: { int32_t s; std::memcpy(&s, q, 4); value = s; break; }
        default: return load_error(source, where + ": unknown component type " + std::to_string(a.componentType));
      }
      if (!finite(value))
        return load_error(source, where + ": element " + std::to_string(i) + " is not finite");
      (*out)[i * width + c] = value;
    }
  }
  return Status::ok();
}

// ---- nodes ------------------------------------------------------------------------------------

Status import_nodes(const tinygltf::Model& g, const std::string& source, Model* m) {
  // The pre-scan counted the top-level arrays; a key written with escapes is counted only here.
  if (g.nodes.size() > static_cast<size_t>(limits::kMaxGltfNodes))
    return load_error(source, std::to_string(g.nodes.size()) + " nodes, more than the limit of " +
                                  std::to_string(limits::kMaxGltfNodes) + " (limits::kMaxGltfNodes)");
  const int n = static_cast<int>(g.nodes.size());
  if (n == 0) return load_error(source, "no nodes");
  m->nodes.assign(n, Node());
  for (int i = 0; i < n; ++i) {
    const tinygltf::Node& gn = g.nodes[i];
    Node& node = m->nodes[i];
    node.name = gn.name.empty() ? "node" + std::to_string(i) : gn.name;
    const std::string where = "node " + std::to_string(i) + " '" + node.name + "'";
    if (gn.matrix.size() == 16) {
      Eigen::Matrix4d mat;
      for (int k = 0; k < 16; ++k) {
        if (!finite(gn.matrix[k])) return load_error(source, where + ": matrix is not finite");
        mat(k % 4, k / 4) = gn.matrix[k];  // column-major
      }
      Eigen::Affine3d affine(mat);
      Eigen::Matrix3d rotation, scaling;
      affine.computeRotationScaling(&rotation, &scaling);
      node.translation = mat.block<3, 1>(0, 3);
      node.rotation = Eigen::Quaterniond(rotation).normalized();
      node.scale = scaling.diagonal();
      // Finite entries near DBL_MAX can overflow inside the decomposition.
      if (!rotation.allFinite() || !scaling.allFinite() || !node.rotation.coeffs().allFinite())
        return load_error(source, where + ": matrix cannot be decomposed into finite translation, rotation and scale");
    } else if (!gn.matrix.empty()) {
      return load_error(source, where + ": matrix has " + std::to_string(gn.matrix.size()) + " numbers, not 16");
    } else {
      if (gn.translation.size() == 3) node.translation = Eigen::Vector3d(gn.translation[0], gn.translation[1], gn.translation[2]);
      else if (!gn.translation.empty()) return load_error(source, where + ": translation is not 3 numbers");
      if (gn.rotation.size() == 4) node.rotation = Eigen::Quaterniond(gn.rotation[3], gn.rotation[0], gn.rotation[1], gn.rotation[2]);
      else if (!gn.rotation.empty()) return load_error(source, where + ": rotation is not 4 numbers");
      if (gn.scale.size() == 3) node.scale = Eigen::Vector3d(gn.scale[0], gn.scale[1], gn.scale[2]);
      else if (!gn.scale.empty()) return load_error(source, where + ": scale is not 3 numbers");
      if (!node.translation.allFinite() || !node.rotation.coeffs().allFinite() || !node.scale.allFinite())
        return load_error(source, where + ": transform is not finite");
      const double norm = node.rotation.norm();
      if (norm < 1e-6) return load_error(source, where + ": rotation quaternion is zero");
      node.rotation.coeffs() /= norm;
    }
    if (gn.mesh >= static_cast<int>(g.meshes.size()) || gn.mesh < -1)
      return load_error(source, where + ": mesh " + std::to_string(gn.mesh) + " does not exist");
    if (gn.skin >= static_cast<int>(g.skins.size()) || gn.skin < -1)
      return load_error(source, where + ": skin " + std::to_string(gn.skin) + " does not exist");
    node.mesh = gn.mesh;
    node.skin = gn.skin;
  }
  for (int i = 0; i < n; ++i) {
    for (int c : g.nodes[i].children) {
      if (c < 0 || c >= n)
        return load_error(source, "node " + std::to_string(i) + " '" + m->nodes[i].name + "': child " +
                                      std::to_string(c) + " does not exist");
      if (c == i || m->nodes[c].parent != -1)
        return load_error(source, "node " + std::to_string(c) + " '" + m->nodes[c].name +
                                      "' has more than one parent (or is its own child)");
      m->nodes[c].parent = i;
    }
  }
  // Cycles: walk up from each node not yet settled, marking the walk; meeting the walk itself is a
  // cycle, meeting a settled node or a root settles the walk. Each node is walked once: O(n).
  std::vector<uint8_t> state(n, 0);  // 0 unvisited, 1 on the current walk, 2 settled
  std::vector<int> walk;
  for (int i = 0; i < n; ++i) {
    walk.clear();
    int p = i;
    while (p != -1 && state[p] == 0) {
      state[p] = 1;
      walk.push_back(p);
      p = m->nodes[p].parent;
    }
    if (p != -1 && state[p] == 1) return load_error(source, node_label(*m, p) + " is in a cycle");
    for (int w : walk) state[w] = 2;
  }
  return Status::ok();
}

// Nodes reachable from the default scene (or every root when the file has no scene): one
// breadth-first pass down the children lists import_nodes checked, O(n).
std::vector<char> scene_membership(const tinygltf::Model& g, const Model& m) {
  const int n = static_cast<int>(m.nodes.size());
  std::vector<char> in(n, 0);
  std::vector<int> queue;
  if (!g.scenes.empty()) {
    const int s = (g.defaultScene >= 0 && g.defaultScene < static_cast<int>(g.scenes.size())) ? g.defaultScene : 0;
    for (int r : g.scenes[s].nodes)
      if (r >= 0 && r < n && !in[r]) { in[r] = 1; queue.push_back(r); }
  } else {
    for (int i = 0; i < n; ++i)
      if (m.nodes[i].parent == -1) { in[i] = 1; queue.push_back(i); }
  }
  for (size_t head = 0; head < queue.size(); ++head)
    for (int c : g.nodes[queue[head]].children)
      if (!in[c]) { in[c] = 1; queue.push_back(c); }
  return in;
}

Status import_skins(const tinygltf::Model& g, const std::string& source, const std::vector<char>& in_scene, Model* m) {
  const int n = static_cast<int>(m->nodes.size());
  for (size_t s = 0; s < g.skins.size(); ++s) {
    const tinygltf::Skin& gs = g.skins[s];
    const std::string where = "skin " + std::to_string(s) + (gs.name.empty() ? "" : " '" + gs.name + "'");
    Skin skin;
    if (gs.joints.empty()) return load_error(source, where + ": has no joints");
    if (gs.joints.size() > static_cast<size_t>(limits::kMaxGltfJointsPerSkin))
      return load_error(source, where + ": " + std::to_string(gs.joints.size()) + " joints, more than the limit of " +
                                    std::to_string(limits::kMaxGltfJointsPerSkin) + " (limits::kMaxGltfJointsPerSkin)");
    for (int j : gs.joints) {
      if (j < 0 || j >= n) return load_error(source, where + ": joint node " + std::to_string(j) + " does not exist");
      if (!in_scene[j])
        return load_error(source, where + ": joint node " + std::to_string(j) + " '" + m->nodes[j].name +
                                      "' is not in the scene");
      skin.joints.push_back(j);
    }
    skin.inverse_bind.assign(skin.joints.size(), Eigen::Matrix4f::Identity());
    if (gs.inverseBindMatrices >= 0) {
      std::vector<double> values;
      Status st = read_accessor(g, gs.inverseBindMatrices, 16, source, where + " inverse bind matrices", &values);
      if (!st) {
        // read_accessor rejects non-finite numbers; say which matrix for this common fault.
        return st;
      }
      if (values.size() != 16 * skin.joints.size())
        return load_error(source, where + ": " + std::to_string(values.size() / 16) + " inverse bind matrices for " +
                                      std::to_string(skin.joints.size()) + " joints");
      for (size_t j = 0; j < skin.joints.size(); ++j) {
        for (int k = 0; k < 16; ++k) skin.inverse_bind[j](k % 4, k / 4) = static_cast<float>(values[16 * j + k]);
        if (std::abs(skin.inverse_bind[j].topLeftCorner<3, 3>().determinant()) < 1e-12f)
          return load_error(source, where + ": inverse bind matrix of joint " + std::to_string(j) + " is singular");
      }
    }
    m->skins.push_back(std::move(skin));
  }
  return Status::ok();
}

Status import_meshes(const tinygltf::Model& g, const std::string& source, Model* m) {
  for (size_t mi = 0; mi < g.meshes.size(); ++mi) {
    const tinygltf::Mesh& gm = g.meshes[mi];
    Mesh mesh;
    mesh.name = gm.name;
    for (size_t pi = 0; pi < gm.primitives.size(); ++pi) {
      const tinygltf::Primitive& gp = gm.primitives[pi];
      const std::string where = "mesh " + std::to_string(mi) + " primitive " + std::to_string(pi);
      if (gp.mode != -1 && gp.mode != TINYGLTF_MODE_TRIANGLES) continue;  // points/lines/strips are not drawn
      auto attr = [&](const char* name) {
        auto it = gp.attributes.find(name);
        return it == gp.attributes.end() ? -1 : it->second;
      };
      Primitive prim;
      std::vector<double> v;
      const int pos = attr("POSITION");
      if (pos < 0) return load_error(source, where + ": no POSITION attribute");
      COMOCAP_RETURN_IF_ERROR(read_accessor(g, pos, 3, source, where + " POSITION", &v));
      const size_t count = v.size() / 3;
      for (size_t i = 0; i < count; ++i) prim.positions.emplace_back(float(v[3 * i]), float(v[3 * i + 1]), float(v[3 * i + 2]));
      auto same_count = [&](const char* name, size_t got) -> Status {
        if (got != count)
          return load_error(source, where + ": " + name + " has " + std::to_string(got) + " elements, POSITION " + std::to_string(count));
        return Status::ok();
      };
      if (int a = attr("NORMAL"); a >= 0) {
        COMOCAP_RETURN_IF_ERROR(read_accessor(g, a, 3, source, where + " NORMAL", &v));
        COMOCAP_RETURN_IF_ERROR(same_count("NORMAL", v.size() / 3));
        for (size_t i = 0; i < count; ++i) prim.normals.emplace_back(float(v[3 * i]), float(v[3 * i + 1]), float(v[3 * i + 2]));
      }
      if (int a = attr("TEXCOORD_0"); a >= 0) {
        COMOCAP_RETURN_IF_ERROR(read_accessor(g, a, 2, source, where + " TEXCOORD_0", &v));
        COMOCAP_RETURN_IF_ERROR(same_count("TEXCOORD_0", v.size() / 2));
        for (size_t i = 0; i < count; ++i) prim.uvs.emplace_back(float(v[2 * i]), float(v[2 * i + 1]));
      }
      const int ja = attr("JOINTS_0"), wa = attr("WEIGHTS_0");
      if ((ja >= 0) != (wa >= 0)) return load_error(source, where + ": JOINTS_0 without WEIGHTS_0 or the reverse");
      if (ja >= 0) {
        COMOCAP_RETURN_IF_ERROR(read_accessor(g, ja, 4, source, where + " JOINTS_0", &v));
        COMOCAP_RETURN_IF_ERROR(same_count("JOINTS_0", v.size() / 4));
        for (size_t i = 0; i < count; ++i) {
          std::array<uint16_t, 4> j{};
          for (int k = 0; k < 4; ++k) {
            const double x = v[4 * i + k];
            if (x < 0 || x > 65535) return load_error(source, where + ": JOINTS_0 value out of range");
            j[k] = static_cast<uint16_t>(x);
          }
          prim.joints.push_back(j);
        }
        COMOCAP_RETURN_IF_ERROR(read_accessor(g, wa, 4, source, where + " WEIGHTS_0", &v));
        COMOCAP_RETURN_IF_ERROR(same_count("WEIGHTS_0", v.size() / 4));
        for (size_t i = 0; i < count; ++i) prim.weights.emplace_back(float(v[4 * i]), float(v[4 * i + 1]), float(v[4 * i + 2]), float(v[4 * i + 3]));
      }
      if (gp.indices >= 0) {
        COMOCAP_RETURN_IF_ERROR(read_accessor(g, gp.indices, 1, source, where + " indices", &v));
        for (double x : v) {
          if (x < 0 || x >= static_cast<double>(count))
            return load_error(source, where + ": index " + std::to_string(static_cast<long long>(x)) + " is outside its " +
                                          std::to_string(count) + " vertices");
          prim.indices.push_back(static_cast<uint32_t>(x));
        }
      } else {
        for (size_t i = 0; i < count; ++i) prim.indices.push_back(static_cast<uint32_t>(i));
      }
      if (prim.indices.size() % 3 != 0) return load_error(source, where + ": index count is not a multiple of 3");
      if (gp.material >= static_cast<int>(g.materials.size()) || gp.material < -1)
        return load_error(source, where + ": material " + std::to_string(gp.material) + " does not exist");
      prim.material = gp.material;
      mesh.primitives.push_back(std::move(prim));
    }
    m->meshes.push_back(std::move(mesh));
  }
  // A skinned node's primitives may only name joints its skin has.
  for (size_t i = 0; i < m->nodes.size(); ++i) {
    const Node& node = m->nodes[i];
    if (node.mesh < 0) continue;
    const size_t joints = node.skin >= 0 ? m->skins[node.skin].joints.size() : 0;
    for (const Primitive& p : m->meshes[node.mesh].primitives) {
      if (p.joints.empty()) continue;
      if (node.skin < 0) continue;  // drawn rigid
      for (const auto& j : p.joints)
        for (int k = 0; k < 4; ++k)
          if (j[k] >= joints)
            return load_error(source, "node " + std::to_string(i) + " '" + node.name + "': vertex joint " + std::to_string(j[k]) +
                                          " is outside its skin's " + std::to_string(joints) + " joints");
    }
  }
  return Status::ok();
}

Status import_materials(const tinygltf::Model& g, const std::string& source, Model* m) {
  for (size_t i = 0; i < g.images.size(); ++i) {
    const tinygltf::Image& im = g.images[i];
    Texture t;
    if (im.width <= 0 || im.height <= 0 || im.component < 1 || im.component > 4 || (im.bits != 8 && im.bits != 16)) {
      m->textures.push_back(t);  // undecodable: an empty texture, the material falls back to its factor
      continue;
    }
    const size_t pixels = static_cast<size_t>(im.width) * im.height;
    const size_t bytes_per = static_cast<size_t>(im.component) * (im.bits / 8);
    if (im.image.size() < pixels * bytes_per)
      return load_error(source, "image " + std::to_string(i) + ": pixel data is shorter than " + std::to_string(im.width) +
                                    "x" + std::to_string(im.height));
    t.width = im.width;
    t.height = im.height;
    t.rgba.resize(pixels * 4);
    for (size_t p = 0; p < pixels; ++p) {
      uint8_t c[4] = {0, 0, 0, 255};
      for (int k = 0; k < im.component; ++k)
        c[k] = im.bits == 8 ? im.image[p * bytes_per + k] : im.image[p * bytes_per + 2 * k + 1];  // 16-bit LE: high byte
      if (im.component == 1 || im.component == 2) {  // grey (+ alpha)
        const uint8_t alpha = im.component == 2 ? c[1] : 255;
        c[1] = c[2] = c[0];
        c[3] = alpha;
      }
      std::memcpy(&t.rgba[p * 4], c, 4);
    }
    m->textures.push_back(std::move(t));
  }
  for (size_t i = 0; i < g.materials.size(); ++i) {
    const tinygltf::Material& gm = g.materials[i];
    Material mat;
    const auto& f = gm.pbrMetallicRoughness.baseColorFactor;
    if (f.size() == 4) {
      mat.base_color = Eigen::Vector4f(float(f[0]), float(f[1]), float(f[2]), float(f[3]));
      if (!mat.base_color.allFinite()) return load_error(source, "material " + std::to_string(i) + ": base colour is not finite");
    }
    const int tex = gm.pbrMetallicRoughness.baseColorTexture.index;
    if (tex >= 0) {
      if (tex >= static_cast<int>(g.textures.size()))
        return load_error(source, "material " + std::to_string(i) + ": texture " + std::to_string(tex) + " does not exist");
      const int image = g.textures[tex].source;
      if (image >= static_cast<int>(m->textures.size()))
        return load_error(source, "texture " + std::to_string(tex) + ": image " + std::to_string(image) + " does not exist");
      if (image >= 0 && !m->textures[image].rgba.empty()) mat.base_color_texture = image;
    }
    m->materials.push_back(mat);
  }
  return Status::ok();
}

// ---- humanoid map -----------------------------------------------------------------------------

bool node_index_of(const tinygltf::Value& v, int n, int* out) {
  if (!v.IsNumber()) return false;
  const double d = v.GetNumberAsDouble();
  if (!(d >= 0 && d < n) || d != std::floor(d)) return false;
  *out = static_cast<int>(d);
  return true;
}

Status import_vrm(const tinygltf::Model& g, const std::string& source, Model* m) {
  const int n = static_cast<int>(m->nodes.size());
  auto it1 = g.extensions.find("VRMC_vrm");
  auto it0 = g.extensions.find("VRM");
  if (it1 != g.extensions.end()) {
    m->vrm_version = 2;
    const tinygltf::Value& ext = it1->second;
    if (!ext.IsObject() || !ext.Has("humanoid") || !ext.Get("humanoid").IsObject() ||
        !ext.Get("humanoid").Has("humanBones") || !ext.Get("humanoid").Get("humanBones").IsObject())
      return load_error(source, "VRMC_vrm extension has no humanoid.humanBones object");
    const tinygltf::Value& bones = ext.Get("humanoid").Get("humanBones");
    for (const std::string& key : bones.Keys()) {
      HumanBone b;
      if (!human_bone_from_name(key, &b)) continue;  // fingers, eyes, jaw: not part of the canonical set
      const tinygltf::Value& entry = bones.Get(key);
      int node = -1;
      if (!entry.IsObject() || !entry.Has("node") || !node_index_of(entry.Get("node"), n, &node))
        return load_error(source, "VRMC_vrm humanoid bone '" + key + "' names no existing node");
      m->humanoid[static_cast<int>(b)] = node;
    }
  } else if (it0 != g.extensions.end()) {
    m->vrm_version = 1;
    const tinygltf::Value& ext = it0->second;
    if (!ext.IsObject() || !ext.Has("humanoid") || !ext.Get("humanoid").IsObject() ||
        !ext.Get("humanoid").Has("humanBones") || !ext.Get("humanoid").Get("humanBones").IsArray())
      return load_error(source, "VRM extension has no humanoid.humanBones array");
    const tinygltf::Value& bones = ext.Get("humanoid").Get("humanBones");
    for (size_t i = 0; i < bones.ArrayLen(); ++i) {
      const tinygltf::Value& entry = bones.Get(static_cast<int>(i));
      if (!entry.IsObject() || !entry.Has("bone") || !entry.Get("bone").IsString())
        return load_error(source, "VRM humanoid bone entry " + std::to_string(i) + " has no bone name");
      const std::string& key = entry.Get("bone").Get<std::string>();
      HumanBone b;
      if (!human_bone_from_name(key, &b)) continue;
      int node = -1;
      if (!entry.Has("node") || !node_index_of(entry.Get("node"), n, &node))
        return load_error(source, "VRM humanoid bone '" + key + "' names no existing node");
      m->humanoid[static_cast<int>(b)] = node;
    }
  }
  return Status::ok();
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Lower-cased, Mixamo-style namespace ("mixamorig:", "mixamorig1_") and Rigify "def-" removed.
std::string normalised_name(const std::string& name) {
  std::string s = lower(name);
  const size_t colon = s.rfind(':');
  if (colon != std::string::npos) s = s.substr(colon + 1);
  for (const char* prefix : {"mixamorig_", "mixamorig1_", "def-", "def_"})
    if (s.rfind(prefix, 0) == 0) s = s.substr(std::strlen(prefix));
  return s;
}

// Candidate names per bone, in order: Unreal/Mesh2Motion, Mixamo/CMU, Blender/Rigify, others.
const std::vector<std::vector<const char*>>& naming_conventions() {
  static const std::vector<std::vector<const char*>> table = {
      {"pelvis", "hips", "hip"},
      {"spine_01", "lowerback", "spine"},
      {"spine_02", "spine1", "chest", "spine.001"},
      {"spine_03", "spine2", "upperchest", "upper_chest", "spine.002"},
      {"neck_01", "neck", "neck1"},
      {"head"},
      {"clavicle_l", "leftshoulder", "shoulder.l", "shoulder_l", "l_shoulder"},
      {"upperarm_l", "leftarm", "upper_arm.l", "upperarm.l", "l_upperarm"},
      {"lowerarm_l", "leftforearm", "forearm.l", "lower_arm.l", "lowerarm.l", "l_forearm"},
      {"hand_l", "lefthand", "hand.l", "l_hand"},
      {"clavicle_r", "rightshoulder", "shoulder.r", "shoulder_r", "r_shoulder"},
      {"upperarm_r", "rightarm", "upper_arm.r", "upperarm.r", "r_upperarm"},
      {"lowerarm_r", "rightforearm", "forearm.r", "lower_arm.r", "lowerarm.r", "r_forearm"},
      {"hand_r", "righthand", "hand.r", "r_hand"},
      {"thigh_l", "leftupleg", "thigh.l", "upper_leg.l", "upperleg.l", "l_thigh"},
      {"calf_l", "leftleg", "shin.l", "lower_leg.l", "lowerleg.l", "l_calf"},
      {"foot_l", "leftfoot", "foot.l", "l_foot"},
      {"ball_l", "lefttoebase", "toe.l", "toes.l", "l_toe"},
      {"thigh_r", "rightupleg", "thigh.r", "upper_leg.r", "upperleg.r", "r_thigh"},
      {"calf_r", "rightleg", "shin.r", "lower_leg.r", "lowerleg.r", "r_calf"},
      {"foot_r", "rightfoot", "foot.r", "r_foot"},
      {"ball_r", "righttoebase", "toe.r", "toes.r", "r_toe"},
  };
  return table;
}

void map_by_names(Model* m) {
  std::vector<std::string> names;
  for (const Node& node : m->nodes) names.push_back(normalised_name(node.name));
  const auto& table = naming_conventions();
  for (int b = 0; b < kBoneCount; ++b) {
    for (const char* candidate : table[b]) {
      auto it = std::find(names.begin(), names.end(), candidate);
      if (it != names.end()) {
        m->humanoid[b] = static_cast<int>(it - names.begin());
        break;
      }
    }
  }
  // CMU's "Spine" is above "LowerBack": with both present, LowerBack is the spine, Spine the chest.
  auto find = [&](const char* s) { auto it = std::find(names.begin(), names.end(), s); return it == names.end() ? -1 : int(it - names.begin()); };
  const int lowerback = find("lowerback"), spine = find("spine");
  if (lowerback >= 0 && spine >= 0) {
    m->humanoid[static_cast<int>(HumanBone::Spine)] = lowerback;
    m->humanoid[static_cast<int>(HumanBone::Chest)] = spine;
    const int spine1 = find("spine1");
    m->humanoid[static_cast<int>(HumanBone::UpperChest)] = spine1;
  }
}

Status check_required(const Model& m, const std::string& source) {
  for (int b = 0; b < kBoneCount; ++b)
    if (human_bone_required(static_cast<HumanBone>(b)) && m.humanoid[b] < 0)
      return Status(COMOCAP_ERROR_BONE_UNMAPPED,
                    source + ": required humanoid bone '" + kBoneNames[b] + "' could not be mapped to a node");
  // A mapped bone must sit below the hips' parent chain consistently: a bone that is its own
  // ancestor's ancestor is impossible (acyclic), but two bones on one node are a mapping error.
  for (int a = 0; a < kBoneCount; ++a)
    for (int b = a + 1; b < kBoneCount; ++b)
      if (m.humanoid[a] >= 0 && m.humanoid[a] == m.humanoid[b])
        return Status(COMOCAP_ERROR_BONE_MAP, source + ": humanoid bones '" + kBoneNames[a] + "' and '" + kBoneNames[b] +
                                                  "' are mapped to one node '" + m.nodes[m.humanoid[a]].name + "'");
  return Status::ok();
}

Status bone_map_into(const std::string& json_text, const std::string& source, const Model& m,
                     std::array<int, kBoneCount>* humanoid) {
  if (json_text.size() > limits::kMaxBoneMapBytes)
    return Status(COMOCAP_ERROR_PARSE, source + ": bone map is " + std::to_string(json_text.size()) +
                                           " bytes, more than the limit of " + std::to_string(limits::kMaxBoneMapBytes) +
                                           " (limits::kMaxBoneMapBytes)");
  COMOCAP_RETURN_IF_ERROR(scan_json(json_text.data(), json_text.size(), 0, source, COMOCAP_ERROR_PARSE, false));
  nlohmann::json j = nlohmann::json::parse(json_text, nullptr, false);
  if (j.is_discarded()) return Status(COMOCAP_ERROR_PARSE, source + ": bone map is not valid JSON");
  if (!j.is_object() || !j.contains("humanoid") || !j["humanoid"].is_object())
    return Status(COMOCAP_ERROR_BONE_MAP, source + ": bone map has no \"humanoid\" object");
  for (auto it = j["humanoid"].begin(); it != j["humanoid"].end(); ++it) {
    HumanBone b;
    if (!human_bone_from_name(it.key(), &b))
      return Status(COMOCAP_ERROR_BONE_MAP, source + ": bone map key '" + it.key() + "' is not a humanoid bone");
    if (it.value().is_null()) { (*humanoid)[static_cast<int>(b)] = -1; continue; }
    if (!it.value().is_string())
      return Status(COMOCAP_ERROR_BONE_MAP, source + ": bone map value for '" + it.key() + "' is not a node name");
    const std::string name = it.value().get<std::string>();
    int found = -1;
    for (size_t i = 0; i < m.nodes.size(); ++i)
      if (m.nodes[i].name == name) { found = static_cast<int>(i); break; }
    if (found < 0)
      return Status(COMOCAP_ERROR_BONE_MAP, source + ": bone map maps '" + it.key() + "' to node '" + name +
                                                "', which " + m.source + " does not have");
    (*humanoid)[static_cast<int>(b)] = found;
  }
  return Status::ok();
}

// Reads a whole file of at most `max_bytes`: a regular file's size is checked before anything is
// read, and any other file (a pipe) is read no further than the limit.
Status read_text_file(const std::string& path, size_t max_bytes, const char* limit_name, comocap_result too_big,
                      std::string* out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status(COMOCAP_ERROR_FILE_IO, path + ": cannot open");
  auto refuse = [&](const std::string& bytes) {
    return Status(too_big, path + ": " + bytes + " bytes, more than the limit of " + std::to_string(max_bytes) + " (" +
                               limit_name + ")");
  };
  std::error_code ec;
  if (std::filesystem::is_regular_file(path, ec)) {
    const uintmax_t bytes = std::filesystem::file_size(path, ec);
    if (!ec && bytes > max_bytes) return refuse(std::to_string(bytes));
  }
  std::string text;
  char buffer[1 << 14];
  while (f.read(buffer, sizeof buffer) || f.gcount() > 0) {
    const size_t got = static_cast<size_t>(f.gcount());
    if (got > max_bytes - text.size()) return refuse("more than " + std::to_string(max_bytes));
    text.append(buffer, got);
  }
  if (f.bad()) return Status(COMOCAP_ERROR_FILE_IO, path + ": read failed");
  *out = std::move(text);
  return Status::ok();
}

// The counts tinygltf returns against the same limits as the pre-scan (authoritative: the scan
// does not decode keys written with escapes).
Status check_counts(const tinygltf::Model& g, const std::string& source) {
  struct Count { const char* what; size_t n; size_t limit; const char* limit_name; };
  const Count counts[] = {
      {"meshes", g.meshes.size(), limits::kMaxGltfMeshes, "limits::kMaxGltfMeshes"},
      {"skins", g.skins.size(), limits::kMaxGltfSkins, "limits::kMaxGltfSkins"},
      {"accessors", g.accessors.size(), limits::kMaxGltfAccessors, "limits::kMaxGltfAccessors"},
      {"buffer views", g.bufferViews.size(), limits::kMaxGltfArrayEntries, "limits::kMaxGltfArrayEntries"},
      {"buffers", g.buffers.size(), limits::kMaxGltfArrayEntries, "limits::kMaxGltfArrayEntries"},
      {"materials", g.materials.size(), limits::kMaxGltfArrayEntries, "limits::kMaxGltfArrayEntries"},
      {"textures", g.textures.size(), limits::kMaxGltfArrayEntries, "limits::kMaxGltfArrayEntries"},
      {"images", g.images.size(), limits::kMaxGltfArrayEntries, "limits::kMaxGltfArrayEntries"},
      {"scenes", g.scenes.size(), limits::kMaxGltfArrayEntries, "limits::kMaxGltfArrayEntries"},
  };
  for (const Count& c : counts)
    if (c.n > c.limit)
      return load_error(source, std::to_string(c.n) + " " + c.what + ", more than the limit of " + std::to_string(c.limit) +
                                    " (" + c.limit_name + ")");
  return Status::ok();
}

// The rest pose as retargeting and rendering will compute it, refused when any of it is not
// finite: every node's local matrix and world matrix (in double, as avatar/world.hpp does, and in
// float, as the renderer does), and every skinning matrix (joint world x inverse bind). Nodes the
// retargeter and renderer turn (humanoid bones) and their ancestors are also refused when singular
// where later code divides by or solves with them: a zero or vanishing local scale (the renderer
// divides by its column norms, in single precision, where squares below ~1e-38 vanish), a zero accumulated x scale (the retargeter divides the hips' translation by it),
// a rank-deficient world rotation-scale part (the renderer solves against it; rank-revealing QR,
// no inverse).
Status check_rest_pose(const Model& m, const std::array<int, kBoneCount>& humanoid, const std::string& source) {
  const int n = static_cast<int>(m.nodes.size());
  const std::vector<int> order = parent_first_order(m);
  if (static_cast<int>(order.size()) != n) return load_error(source, "the node hierarchy has a cycle");
  auto fits_float = [](const Eigen::Matrix4d& a) { return a.allFinite() && a.cwiseAbs().maxCoeff() <= double(FLT_MAX); };
  // Mapped bones and their ancestors, each marked once.
  std::vector<char> turned(n, 0);
  for (int b = 0; b < kBoneCount; ++b)
    for (int p = humanoid[b]; p >= 0 && p < n && !turned[p]; p = m.nodes[p].parent) turned[p] = 1;
  Matrix4dVector world(n);
  std::vector<Eigen::Matrix4f> world_f(n);
  std::vector<double> x_scale(n, 1.0);
  for (int i : order) {
    const Node& node = m.nodes[i];
    const int p = node.parent;
    const Eigen::Matrix4d local = local_matrix(node);
    if (!fits_float(local))
      return load_error(source, node_label(m, i) + ": rest local matrix is not finite in single precision");
    world[i] = p >= 0 ? Eigen::Matrix4d(world[p] * local) : local;
    if (!fits_float(world[i]))
      return load_error(source, node_label(m, i) + ": rest world matrix is not finite (in double or single precision)");
    const Eigen::Matrix4f local_f = local.cast<float>();
    world_f[i] = p >= 0 ? Eigen::Matrix4f(world_f[p] * local_f) : local_f;
    if (!world_f[i].allFinite())
      return load_error(source, node_label(m, i) + ": rest world matrix is not finite in single precision");
    x_scale[i] = (p >= 0 ? x_scale[p] : 1.0) * node.scale.x();
    if (!turned[i]) continue;
    for (int c = 0; c < 3; ++c) {
      const float norm = local_f.col(c).head<3>().norm();
      if (!(norm >= FLT_MIN) || !std::isfinite(1.0f / norm))
        return load_error(source, node_label(m, i) + ": a humanoid bone or its ancestor has a zero (or vanishing) scale");
    }
    if (!(std::abs(x_scale[i]) >= DBL_MIN) || !std::isfinite(1.0 / x_scale[i]))
      return load_error(source, node_label(m, i) + ": a humanoid bone or its ancestor has a zero accumulated scale");
    const Eigen::ColPivHouseholderQR<Eigen::Matrix3f> qr(world_f[i].topLeftCorner<3, 3>());
    if (qr.rank() < 3)
      return load_error(source, node_label(m, i) + ": a humanoid bone or its ancestor has a singular rest world matrix");
  }
  for (size_t s = 0; s < m.skins.size(); ++s) {
    const Skin& skin = m.skins[s];
    for (size_t j = 0; j < skin.joints.size(); ++j) {
      const int node = skin.joints[j];
      const Eigen::Matrix4f a = world[node].cast<float>() * skin.inverse_bind[j];
      const Eigen::Matrix4f b = world_f[node] * skin.inverse_bind[j];
      if (!a.allFinite() || !b.allFinite())
        return load_error(source, "skin " + std::to_string(s) + " joint " + std::to_string(j) + " (" + node_label(m, node) +
                                      "): rest skinning matrix is not finite");
    }
  }
  return Status::ok();
}

Status convert(const tinygltf::Model& g, const std::string& source, const ImportOptions& options, Model* out) {
  Model m;
  m.source = source;
  COMOCAP_RETURN_IF_ERROR(check_counts(g, source));
  COMOCAP_RETURN_IF_ERROR(import_nodes(g, source, &m));
  const std::vector<char> in_scene = scene_membership(g, m);
  COMOCAP_RETURN_IF_ERROR(import_skins(g, source, in_scene, &m));
  COMOCAP_RETURN_IF_ERROR(import_meshes(g, source, &m));
  COMOCAP_RETURN_IF_ERROR(import_materials(g, source, &m));
  COMOCAP_RETURN_IF_ERROR(import_vrm(g, source, &m));
  if (m.vrm_version == 0) map_by_names(&m);
  std::string bone_map = options.bone_map_json;
  std::string bone_map_source = source + " bone map";
  if (!options.bone_map_path.empty()) {
    COMOCAP_RETURN_IF_ERROR(read_text_file(options.bone_map_path, limits::kMaxBoneMapBytes, "limits::kMaxBoneMapBytes",
                                           COMOCAP_ERROR_PARSE, &bone_map));
    bone_map_source = options.bone_map_path;
  }
  const bool has_bone_map = !bone_map.empty();
  if (has_bone_map) COMOCAP_RETURN_IF_ERROR(bone_map_into(bone_map, bone_map_source, m, &m.humanoid));
  if (m.skins.empty() && m.vrm_version == 0 && !has_bone_map)
    return Status(COMOCAP_ERROR_AVATAR_NO_SKIN, source + ": has no skin and no VRM humanoid map (nothing to pose)");
  COMOCAP_RETURN_IF_ERROR(check_required(m, has_bone_map ? bone_map_source : source));
  COMOCAP_RETURN_IF_ERROR(check_rest_pose(m, m.humanoid, source));
  *out = std::move(m);
  return Status::ok();
}

}  // namespace

const char* human_bone_name(HumanBone bone) {
  const int b = static_cast<int>(bone);
  return (b >= 0 && b < kBoneCount) ? kBoneNames[b] : nullptr;
}

bool human_bone_from_name(const std::string& name, HumanBone* out) {
  for (int b = 0; b < kBoneCount; ++b)
    if (name == kBoneNames[b]) {
      *out = static_cast<HumanBone>(b);
      return true;
    }
  return false;
}

bool human_bone_required(HumanBone bone) {
  switch (bone) {
    case HumanBone::Chest: case HumanBone::UpperChest: case HumanBone::Neck:
    case HumanBone::LeftShoulder: case HumanBone::RightShoulder:
    case HumanBone::LeftToes: case HumanBone::RightToes: case HumanBone::Count:
      return false;
    default:
      return true;
  }
}

Status check_json_nesting(const char* text, size_t size, size_t offset, const std::string& name, comocap_result code) {
  return scan_json(text, size, offset, name, code, false);
}

Status check_gltf_bytes(const uint8_t* data, size_t size, const std::string& name) {
  if (data == nullptr || size == 0) return load_error(name, "empty input");
  if (size > limits::kMaxAvatarFileBytes)
    return load_error(name, std::to_string(size) + " bytes, more than the limit of " +
                                std::to_string(limits::kMaxAvatarFileBytes) + " (limits::kMaxAvatarFileBytes)");
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  if (!binary) return scan_json(reinterpret_cast<const char*>(data), size, 0, name, COMOCAP_ERROR_AVATAR_LOAD, true);
  // GLB: a 12-byte header (magic, version, length), then chunks of (length, type, data); the
  // first is the JSON. Every length is checked against the bytes there are before it is used.
  if (size < 20) return load_error(name, "binary glTF truncated: " + std::to_string(size) + " bytes, the header needs 20");
  const uint32_t version = le32(data + 4), length = le32(data + 8), json_length = le32(data + 12), json_type = le32(data + 16);
  if (length > size)
    return load_error(name, "binary glTF truncated at offset " + std::to_string(size) + ": the header says " +
                                std::to_string(length) + " bytes");
  if (version != 2) return load_error(name, "binary glTF: byte offset 4: version " + std::to_string(version) + ", not 2");
  if (length < 20)
    return load_error(name, "binary glTF: byte offset 8: the header says " + std::to_string(length) +
                                " bytes, less than the 20 of the header and the first chunk header");
  if (20 + static_cast<uint64_t>(json_length) > length)
    return load_error(name, "binary glTF: the JSON chunk at offset 20 (" + std::to_string(json_length) +
                                " bytes) runs past the end at offset " + std::to_string(length));
  if (json_type != 0x4E4F534Au)
    return load_error(name, "binary glTF: byte offset 16: the first chunk has type " + hex32(json_type) + ", not JSON");
  uint64_t at = 20 + static_cast<uint64_t>(json_length);
  for (int chunk = 1; at < length; ++chunk) {
    if (length - at < 8)
      return load_error(name, "binary glTF: chunk " + std::to_string(chunk) + " at byte offset " + std::to_string(at) +
                                  ": its 8-byte header runs past the end at offset " + std::to_string(length));
    const uint32_t chunk_length = le32(data + at);
    if (chunk_length > length - at - 8)
      return load_error(name, "binary glTF: chunk " + std::to_string(chunk) + " at byte offset " + std::to_string(at) + " (" +
                                  std::to_string(chunk_length) + " bytes) runs past the end at offset " + std::to_string(length));
    at += 8 + static_cast<uint64_t>(chunk_length);
  }
  return scan_json(reinterpret_cast<const char*>(data + 20), json_length, 20, name, COMOCAP_ERROR_AVATAR_LOAD, true);
}

namespace {

// External buffers and images of a .gltf read from disk: regular files within the size limit.
bool read_external_file(std::vector<unsigned char>* out, std::string* err, const std::string& path, void*) {
  std::error_code ec;
  const bool regular = std::filesystem::is_regular_file(path, ec);
  const uintmax_t bytes = regular ? std::filesystem::file_size(path, ec) : 0;
  if (!regular || ec) {
    if (err) *err += "external file '" + path + "' is not a readable regular file\n";
    return false;
  }
  if (bytes > limits::kMaxAvatarFileBytes) {
    if (err)
      *err += "external file '" + path + "' is " + std::to_string(bytes) + " bytes, more than the limit of " +
              std::to_string(limits::kMaxAvatarFileBytes) + " (limits::kMaxAvatarFileBytes)\n";
    return false;
  }
  std::ifstream f(path, std::ios::binary);
  out->resize(static_cast<size_t>(bytes));
  if (!f || !f.read(reinterpret_cast<char*>(out->data()), static_cast<std::streamsize>(bytes))) {
    if (err) *err += "external file '" + path + "' could not be read\n";
    return false;
  }
  return true;
}

// base_dir empty: external buffers and images are refused (memory input, the fuzzer).
Status parse(const uint8_t* data, size_t size, const std::string& name, const std::string& base_dir,
             const ImportOptions& options, Model* out) {
  COMOCAP_RETURN_IF_ERROR(check_gltf_bytes(data, size, name));
  tinygltf::TinyGLTF loader;
  tinygltf::FsCallbacks fs{};
  fs.ExpandFilePath = [](const std::string& p, void*) { return p; };
  fs.WriteWholeFile = [](std::string*, const std::string&, const std::vector<unsigned char>&, void*) { return false; };
  fs.user_data = nullptr;
  if (base_dir.empty()) {
    fs.FileExists = [](const std::string&, void*) { return false; };
    fs.ReadWholeFile = [](std::vector<unsigned char>*, std::string* err, const std::string& p, void*) {
      if (err) *err += "external file '" + p + "' is not read (buffers and images must be embedded)\n";
      return false;
    };
  } else {
    fs.FileExists = [](const std::string& p, void*) {
      std::error_code ec;
      return std::filesystem::is_regular_file(p, ec);
    };
    fs.ReadWholeFile = read_external_file;
  }
  loader.SetFsCallbacks(fs);
  tinygltf::Model g;
  std::string err, warn;
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  bool ok = false;
  try {
    ok = binary ? loader.LoadBinaryFromMemory(&g, &err, &warn, data, static_cast<unsigned>(size), base_dir)
                : loader.LoadASCIIFromString(&g, &err, &warn, reinterpret_cast<const char*>(data), static_cast<unsigned>(size), base_dir);
  } catch (const std::exception& e) {
    return load_error(name, std::string("glTF parse failed: ") + e.what());
  }
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    return load_error(name, (binary ? "binary glTF" : "glTF JSON") + std::string(" could not be parsed: ") +
                                (err.empty() ? "unknown error" : err));
  }
  return convert(g, name, options, out);
}

}  // namespace

Status load_avatar_from_memory(const uint8_t* data, size_t size, const std::string& name,
                               const ImportOptions& options, Model* out) {
  return parse(data, size, name, "", options, out);
}

Status load_avatar(const std::string& path, const ImportOptions& options, Model* out) {
  std::string bytes;
  static_assert(limits::kMaxAvatarFileBytes < (uint64_t(1) << 32), "tinygltf takes the size as unsigned int");
  Status st = read_text_file(path, limits::kMaxAvatarFileBytes, "limits::kMaxAvatarFileBytes", COMOCAP_ERROR_AVATAR_LOAD, &bytes);
  if (!st) return st;
  const size_t slash = path.find_last_of('/');
  const std::string base_dir = slash == std::string::npos ? std::string(".") : path.substr(0, slash + 1);
  return parse(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), path, base_dir, options, out);
}

Status load_avatar(const std::string& path, Model* out) { return load_avatar(path, ImportOptions(), out); }

Status apply_bone_map(const std::string& json_text, const std::string& source, Model* model) {
  std::array<int, kBoneCount> humanoid = model->humanoid;
  COMOCAP_RETURN_IF_ERROR(bone_map_into(json_text, source, *model, &humanoid));
  Model probe;
  probe.nodes = model->nodes;
  probe.humanoid = humanoid;
  COMOCAP_RETURN_IF_ERROR(check_required(probe, source));
  probe.skins = model->skins;
  COMOCAP_RETURN_IF_ERROR(check_rest_pose(probe, humanoid, model->source));
  model->humanoid = humanoid;
  return Status::ok();
}

}  // namespace comocap::avatar
