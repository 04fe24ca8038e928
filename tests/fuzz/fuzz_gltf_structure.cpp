// libFuzzer target with a structure-aware mutator for glTF: on top of a valid small glTF (or the
// JSON chunk of a .glb/.vrm, its BIN chunk kept), it nests (wraps values in arrays and objects,
// up to far past limits::kMaxJsonDepth), chains (puts a long parent chain of new nodes above the
// scene, root-first or root-last, or links nodes into cycles), and scales (extreme or zero
// matrices, scales and translations on one node, on a node and its ancestors, or on all nodes;
// extreme numbers anywhere). The checks are fuzz_avatar's (avatar_checks.hpp). Run with a large
// -max_len (scripts/fuzz.sh passes 1 MiB: chains of ~25,000 nodes, nesting of 100,000 levels; 4 MiB
// lets chains pass kMaxGltfNodes, at a third of the speed).
#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "avatar_checks.hpp"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace {

using nlohmann::json;
using Rng = std::minstd_rand;

size_t pick(Rng& rng, size_t n) { return n ? std::uniform_int_distribution<size_t>(0, n - 1)(rng) : 0; }

double extreme(Rng& rng) {
  static const double kValues[] = {1.7976931348623157e308, -1.7976931348623157e308, 1e308, 1e200, 1e155, 3.4028234e38,
                                   3.5e38, 1e20, 1e-20, 1e-30, 1e-38, 1e-45, 4.9e-324, 2.2250738585072014e-308,
                                   0.0, -0.0, 1.0, -1.0};
  return kValues[pick(rng, sizeof kValues / sizeof kValues[0])];
}

// A glTF input split into its JSON and (for GLB) everything after the JSON chunk.
struct Split {
  bool glb = false;
  std::string json, tail;
};

Split split(const uint8_t* data, size_t size) {
  Split s;
  if (size >= 20 && std::memcmp(data, "glTF", 4) == 0) {
    uint32_t n;
    std::memcpy(&n, data + 12, 4);
    if (20 + static_cast<uint64_t>(n) <= size) {
      s.glb = true;
      s.json.assign(reinterpret_cast<const char*>(data) + 20, n);
      s.tail.assign(reinterpret_cast<const char*>(data) + 20 + n, size - 20 - n);
      return s;
    }
  }
  s.json.assign(reinterpret_cast<const char*>(data), size);
  return s;
}

std::string join(const Split& s) {
  if (!s.glb) return s.json;
  std::string j = s.json;
  while (j.size() % 4) j += ' ';
  std::string out(20, '\0');
  auto put = [&](size_t at, uint32_t v) { std::memcpy(&out[at], &v, 4); };
  std::memcpy(&out[0], "glTF", 4);
  put(4, 2);
  put(8, static_cast<uint32_t>(20 + j.size() + s.tail.size()));
  put(12, static_cast<uint32_t>(j.size()));
  std::memcpy(&out[16], "JSON", 4);
  return out + j + s.tail;
}

// Text-level nesting, no parse: K brackets around the value that starts at a random structural
// position (after ':' or '[' or ','), its end found by a string-aware bracket match.
bool nest_text(Rng& rng, std::string* text, size_t budget) {
  std::vector<size_t> starts;
  bool in_string = false, escaped = false;
  for (size_t i = 0; i < text->size(); ++i) {
    const char c = (*text)[i];
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    if ((c == ':' || c == '[' || c == ',') && i + 1 < text->size()) starts.push_back(i + 1);
  }
  if (starts.empty()) return false;
  const size_t begin = starts[pick(rng, starts.size())];
  // The value's end: the first ',' ']' '}' at its own level.
  size_t end = begin;
  int depth = 0;
  in_string = escaped = false;
  for (; end < text->size(); ++end) {
    const char c = (*text)[end];
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') ++depth;
    else if (c == ']' || c == '}') { if (depth == 0) break; --depth; }
    else if (c == ',' && depth == 0) break;
  }
  static const size_t kDepths[] = {1, 2, 8, 62, 63, 64, 65, 1000, 10000, 100000};
  size_t k = kDepths[pick(rng, sizeof kDepths / sizeof kDepths[0])];
  k = std::min(k, budget / 2);
  if (k == 0) return false;
  const bool objects = pick(rng, 4) == 0;  // {"a":{"a":...}} instead of [[...]]
  std::string open, close;
  for (size_t i = 0; i < k; ++i) {
    open += objects ? "{\"a\":" : "[";
    close += objects ? "}" : "]";
  }
  if (objects && open.size() + close.size() > budget) return false;
  text->insert(end, close);
  text->insert(begin, open);
  return true;
}

// Every value of the tree, for picking one (iterative: the tree is at most kMaxJsonDepth deep).
std::vector<json*> all_values(json* root) {
  std::vector<json*> out{root};
  for (size_t i = 0; i < out.size(); ++i)
    if (out[i]->is_structured())
      for (auto& v : *out[i]) out.push_back(&v);
  return out;
}

// A chain of `n` new nodes above the scene's roots.
void chain(Rng& rng, json* g, size_t n) {
  json& nodes = (*g)["nodes"];
  if (!nodes.is_array()) nodes = json::array();
  const size_t first = nodes.size();
  json roots = json::array();
  if (g->contains("scenes") && (*g)["scenes"].is_array() && !(*g)["scenes"].empty() && (*g)["scenes"][0].is_object() &&
      (*g)["scenes"][0].contains("nodes"))
    roots = (*g)["scenes"][0]["nodes"];
  const bool root_last = pick(rng, 2) == 0;
  for (size_t k = 0; k < n; ++k) {
    // root_last: the top is the last new node, node first+k's child is first+k-1.
    json node = {{"name", "c" + std::to_string(k)}};
    json children = json::array();
    const size_t below = root_last ? k : n - 1 - k;  // distance from the bottom of the chain
    if (below == 0) children = roots;
    else children.push_back(root_last ? first + k - 1 : first + k + 1);
    node["children"] = children;
    if (pick(rng, 3) == 0) node["scale"] = {extreme(rng), extreme(rng), extreme(rng)};
    nodes.push_back(node);
  }
  const size_t top = root_last ? first + n - 1 : first;
  (*g)["scenes"] = json::array({json{{"nodes", json::array({top})}}});
  (*g)["scene"] = 0;
}

void scale_nodes(Rng& rng, json* g) {
  json& nodes = (*g)["nodes"];
  if (!nodes.is_array() || nodes.empty()) return;
  auto set = [&](json& node, int kind, double v) {
    if (!node.is_object()) return;
    switch (kind) {
      case 0: node.erase("translation"); node.erase("rotation"); node.erase("scale");
              node["matrix"] = {v, 0, 0, 0, 0, v, 0, 0, 0, 0, v, 0, 0, 0, 0, 1}; break;
      case 1: node.erase("matrix"); node["scale"] = {v, v, v}; break;
      case 2: node.erase("matrix"); node["scale"] = {1, v, 1}; break;
      case 3: node.erase("matrix"); node["translation"] = {v, v, v}; break;
      default: {
        node.erase("translation"); node.erase("rotation"); node.erase("scale");
        json m = json::array();
        for (int i = 0; i < 16; ++i) m.push_back(pick(rng, 2) ? extreme(rng) : 0.0);
        node["matrix"] = m;
      }
    }
  };
  const int kind = static_cast<int>(pick(rng, 5));
  const double v = extreme(rng);
  switch (pick(rng, 3)) {
    case 0: set(nodes[pick(rng, nodes.size())], kind, v); break;
    case 1:  // a node and all its ancestors
    {
      std::vector<int> parent(nodes.size(), -1);
      for (size_t i = 0; i < nodes.size(); ++i)
        if (nodes[i].is_object() && nodes[i].contains("children") && nodes[i]["children"].is_array())
          for (const json& c : nodes[i]["children"])
            if (c.is_number_unsigned() && c.get<size_t>() < nodes.size()) parent[c.get<size_t>()] = static_cast<int>(i);
      size_t steps = 0;
      for (int p = static_cast<int>(pick(rng, nodes.size())); p >= 0 && steps <= nodes.size(); p = parent[p], ++steps)
        set(nodes[p], kind, v);
      break;
    }
    default:
      for (json& node : nodes) set(node, kind, v);
  }
}

bool mutate_tree(Rng& rng, json* g, size_t budget) {
  std::vector<json*> values = all_values(g);
  switch (pick(rng, 6)) {
    case 0: {  // nest: wrap a value in 1..3 arrays or objects
      json* v = values[pick(rng, values.size())];
      for (size_t k = 1 + pick(rng, 3); k > 0; --k) *v = pick(rng, 2) ? json::array({*v}) : json{{"a", *v}};
      return true;
    }
    case 1:
    case 2: {  // chain, as long as the size budget allows (about 40 bytes a node); long ones
               // (past kMaxGltfNodes) one time in five, as each costs a second to run
      static const size_t kShort[] = {2, 10, 100, 1000}, kLong[] = {20000, 65536, 70000};
      const size_t wanted = pick(rng, 5) ? kShort[pick(rng, 4)] : kLong[pick(rng, 3)];
      const size_t n = std::min(wanted, budget / 40);
      if (n == 0) return false;
      if (!g->is_object()) return false;
      chain(rng, g, n);
      return true;
    }
    case 3:
      if (!g->is_object()) return false;
      scale_nodes(rng, g);
      return true;
    case 4: {  // a cycle or a second parent
      if (!g->is_object() || !g->contains("nodes") || !(*g)["nodes"].is_array() || (*g)["nodes"].empty()) return false;
      json& nodes = (*g)["nodes"];
      json& node = nodes[pick(rng, nodes.size())];
      if (!node.is_object()) return false;
      if (!node.contains("children") || !node["children"].is_array()) node["children"] = json::array();
      node["children"].push_back(pick(rng, nodes.size()));
      return true;
    }
    default: {  // an extreme number in place of any number
      std::vector<json*> numbers;
      for (json* v : values)
        if (v->is_number()) numbers.push_back(v);
      if (numbers.empty()) return false;
      *numbers[pick(rng, numbers.size())] = extreme(rng);
      return true;
    }
  }
}

}  // namespace

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  Rng rng(seed);
  if (size == 0 || pick(rng, 5) == 0) return LLVMFuzzerMutate(data, size, max_size);
  Split s = split(data, size);
  const size_t overhead = size - s.json.size() + 8;
  const size_t budget = max_size > size + overhead ? max_size - size - overhead : 0;
  bool changed = false;
  // Parse only what the importer's own scan lets through (no deep recursion in the mutator), and
  // only small inputs: the long chains this makes are mutated further at the byte level.
  constexpr size_t kMaxParsed = size_t(256) << 10;
  const bool parseable =
      s.json.size() <= kMaxParsed &&
      comocap::avatar::check_json_nesting(s.json.data(), s.json.size(), 0, "mutator", COMOCAP_ERROR_PARSE).is_ok();
  if (!parseable && s.json.size() > kMaxParsed && pick(rng, 2)) return LLVMFuzzerMutate(data, size, max_size);
  json g = parseable ? json::parse(s.json, nullptr, false) : json();
  if (parseable && !g.is_discarded() && pick(rng, 4) != 0) {
    changed = mutate_tree(rng, &g, budget);
    if (changed) s.json = g.dump();
  }
  if (!changed) changed = nest_text(rng, &s.json, budget);
  if (!changed) return LLVMFuzzerMutate(data, size, max_size);
  const std::string out = join(s);
  if (out.size() > max_size) return LLVMFuzzerMutate(data, size, max_size);
  std::memcpy(data, out.data(), out.size());
  return out.size();
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  comocap::fuzz::check_avatar_bytes(data, size);
  return 0;
}
