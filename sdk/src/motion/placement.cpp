#include "motion/placement.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/json_depth.hpp"
#include "core/limits.hpp"
#include "motion/text_file.hpp"

namespace comocap::sim {

namespace {

Status read_text(const std::string& path, std::string* out) {
  return read_text_file(path, limits::kMaxMotionFileBytes, out);
}

bool read_vec3(const nlohmann::json& j, Vec3* out) {
  if (!j.is_array() || j.size() != 3) return false;
  for (int a = 0; a < 3; ++a) {
    if (!j[static_cast<size_t>(a)].is_number()) return false;
    (*out)[a] = j[static_cast<size_t>(a)].get<double>();
    if (!std::isfinite((*out)[a])) return false;
  }
  return true;
}

// nlohmann's parse error carries a byte offset; turn it into a line number.
int line_at_byte(const std::string& text, size_t byte) {
  int line = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) line += text[i] == '\n' ? 1 : 0;
  return line;
}

Status parse_json(const std::string& text, const std::string& origin, nlohmann::json* out) {
  // Nesting is held to the limit before the document is built.
  COMOCAP_RETURN_IF_ERROR(check_json_depth(text, origin, COMOCAP_ERROR_PARSE));
  try {
    *out = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    return {COMOCAP_ERROR_PARSE, origin + ":" + std::to_string(line_at_byte(text, e.byte)) +
                                     ": not valid JSON"};
  }
  return Status::ok();
}

}  // namespace

int Placement::line_of(const std::string& needle) const {
  const size_t at = text.find(needle);
  return at == std::string::npos ? 0 : line_at_byte(text, at);
}

Placement default_placement() {
  Placement p;
  p.origin = "built-in placement";
  // Offsets put each transceiver on the body surface (outside the bone capsules of the
  // occlusion model): head front, chest and belt front, top of shoulders, elbows and wrists,
  // front of knees and ankles.
  p.sites = {
      {"head", "Head", Vec3(0.0, 0.08, 0.10)},
      {"chest", "Spine1", Vec3(0.0, 0.05, 0.14)},
      {"pelvis", "Hips", Vec3(0.0, 0.0, 0.14)},
      {"left_shoulder", "LeftArm", Vec3(0.0, 0.06, 0.0)},
      {"right_shoulder", "RightArm", Vec3(0.0, 0.06, 0.0)},
      {"left_elbow", "LeftForeArm", Vec3(0.0, 0.05, 0.0)},
      {"right_elbow", "RightForeArm", Vec3(0.0, 0.05, 0.0)},
      {"left_wrist", "LeftHand", Vec3(0.0, 0.045, 0.0)},
      {"right_wrist", "RightHand", Vec3(0.0, 0.045, 0.0)},
      {"left_knee", "LeftLeg", Vec3(0.0, 0.0, 0.08)},
      {"right_knee", "RightLeg", Vec3(0.0, 0.0, 0.08)},
      {"left_ankle", "LeftFoot", Vec3(0.0, 0.0, 0.065)},
      {"right_ankle", "RightFoot", Vec3(0.0, 0.0, 0.065)},
  };
  return p;
}

Status parse_placement_json(const std::string& text, const std::string& origin, Placement* out) {
  nlohmann::json doc;
  COMOCAP_RETURN_IF_ERROR(parse_json(text, origin, &doc));
  Placement p;
  p.origin = origin;
  p.text = text;
  auto bad = [&](const std::string& needle, const std::string& what) {
    const int line = p.line_of(needle);
    return Status(COMOCAP_ERROR_PARSE,
                  origin + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + what);
  };
  if (!doc.is_object() || !doc.contains("sites") || !doc["sites"].is_array()) {
    return bad("{", "the top level must be an object with a \"sites\" array");
  }
  size_t i = 0;
  for (const auto& js : doc["sites"]) {
    const std::string where = "sites[" + std::to_string(i++) + "]";
    if (!js.is_object() || !js.contains("name") || !js["name"].is_string() ||
        !js.contains("joint") || !js["joint"].is_string()) {
      return bad("\"sites\"", where + " needs string fields \"name\" and \"joint\"");
    }
    PlacementSite s;
    s.name = js["name"].get<std::string>();
    s.joint = js["joint"].get<std::string>();
    if (s.name.empty()) return bad("\"sites\"", where + ": empty name");
    for (const auto& other : p.sites) {
      if (other.name == s.name) return bad("\"" + s.name + "\"", where + ": site \"" + s.name + "\" appears twice");
    }
    if (js.contains("offset") && !read_vec3(js["offset"], &s.offset)) {
      return bad("\"" + s.name + "\"", where + ": \"offset\" must be an array of 3 finite numbers (m)");
    }
    p.sites.push_back(std::move(s));
  }
  if (p.sites.empty()) return bad("\"sites\"", "\"sites\" is empty");
  if (p.sites.size() > 99) return bad("\"sites\"", "at most 99 sites per person");
  *out = std::move(p);
  return Status::ok();
}

Status load_placement_json(const std::string& path, Placement* out) {
  std::string text;
  COMOCAP_RETURN_IF_ERROR(read_text(path, &text));
  return parse_placement_json(text, path, out);
}

Status make_layout(const std::string& name_or_path, Layout* out) {
  Layout l;
  l.name = name_or_path;
  // The CMU pair walks along Z around x = 0.6 m; rooms are 6 m x 6 m centred there.
  constexpr double kX0 = -2.4, kX1 = 3.6, kZ0 = -3.0, kZ1 = 3.0, kLow = 0.3, kHigh = 2.5;
  if (name_or_path == "paper2") {
    // Two transceivers on tripods at 1.9 m, on two of three tripods around the walking area.
    l.transceivers = {{"tripod1", Vec3(-1.6, 1.9, 2.2)}, {"tripod2", Vec3(2.8, 1.9, -2.2)}};
  } else if (name_or_path == "room4") {
    // Four corners, alternating heights, so that the four are not coplanar.
    l.transceivers = {{"corner1_low", Vec3(kX0, kLow, kZ0)},
                      {"corner2_high", Vec3(kX1, kHigh, kZ0)},
                      {"corner3_low", Vec3(kX1, kLow, kZ1)},
                      {"corner4_high", Vec3(kX0, kHigh, kZ1)}};
  } else if (name_or_path == "room8") {
    l.transceivers = {{"corner1_low", Vec3(kX0, kLow, kZ0)},   {"corner2_low", Vec3(kX1, kLow, kZ0)},
                      {"corner3_low", Vec3(kX1, kLow, kZ1)},   {"corner4_low", Vec3(kX0, kLow, kZ1)},
                      {"corner1_high", Vec3(kX0, kHigh, kZ0)}, {"corner2_high", Vec3(kX1, kHigh, kZ0)},
                      {"corner3_high", Vec3(kX1, kHigh, kZ1)}, {"corner4_high", Vec3(kX0, kHigh, kZ1)}};
  } else {
    std::string text;
    const Status read = read_text(name_or_path, &text);
    if (!read) {
      return {read.code(), read.message() + " (a layout is paper2, room4, room8 or a JSON file)"};
    }
    nlohmann::json doc;
    COMOCAP_RETURN_IF_ERROR(parse_json(text, name_or_path, &doc));
    if (!doc.is_object() || !doc.contains("environment") || !doc["environment"].is_array()) {
      return {COMOCAP_ERROR_PARSE, name_or_path + ": the top level must be an object with an \"environment\" array"};
    }
    size_t i = 0;
    for (const auto& je : doc["environment"]) {
      const std::string where = "environment[" + std::to_string(i++) + "]";
      EnvTransceiver e;
      e.name = "env" + std::to_string(i);
      if (!je.is_object() || !je.contains("position") || !read_vec3(je["position"], &e.position)) {
        const size_t at = text.find("\"environment\"");
        return {COMOCAP_ERROR_PARSE, name_or_path + ":" + std::to_string(line_at_byte(text, at)) + ": " +
                                         where + " needs \"position\": an array of 3 finite numbers (m)"};
      }
      if (je.contains("name") && je["name"].is_string()) e.name = je["name"].get<std::string>();
      l.transceivers.push_back(std::move(e));
    }
    if (l.transceivers.empty() || l.transceivers.size() > 64) {
      return {COMOCAP_ERROR_PARSE, name_or_path + ": \"environment\" must hold 1 to 64 transceivers"};
    }
  }
  *out = std::move(l);
  return Status::ok();
}

}  // namespace comocap::sim
