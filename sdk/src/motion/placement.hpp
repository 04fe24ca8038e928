// Where the transceivers sit on a body: named sites on skeleton joints with offsets, and where
// the environment transceivers stand in the room (layouts).
#pragma once

#include <string>
#include <vector>

#include "core/status.hpp"
#include "core/types.hpp"

namespace comocap::sim {

// One body-worn transceiver: attached to `joint`, at `offset` (metres) in the joint's own frame
// (for the CMU skeleton the frames are world-aligned in the rest pose: +X the actor's left,
// +Y up, +Z forward).
struct PlacementSite {
  std::string name;
  std::string joint;
  Vec3 offset = Vec3::Zero();
};

struct Placement {
  std::vector<PlacementSite> sites;
  std::string origin;  // "built-in" or the file it came from (for error messages)
  std::string text;    // the file's text, to find the line of a name in errors
  // The line (1-based) where `needle` first appears in text, 0 if unknown.
  int line_of(const std::string& needle) const;
};

// The paper's Figure 2: 13 transceivers on head, torso and limbs (see docs/simulator.md).
Placement default_placement();
// JSON: {"sites": [{"name": "head", "joint": "Head", "offset": [0, 0.1, 0.09]}, ...]}.
Status load_placement_json(const std::string& path, Placement* out);
Status parse_placement_json(const std::string& text, const std::string& origin, Placement* out);

struct EnvTransceiver {
  std::string name;
  Vec3 position = Vec3::Zero();
};

struct Layout {
  std::string name;
  std::vector<EnvTransceiver> transceivers;
};

// "paper2", "room4", "room8", or a JSON file {"environment": [{"name": .., "position": [x,y,z]}]}.
Status make_layout(const std::string& name_or_path, Layout* out);

}  // namespace comocap::sim
