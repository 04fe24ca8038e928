// The state layout every part of the filter shares: every body transceiver's [p, v] (6 numbers),
// users' blocks contiguous in rig order, so that the aggregate state of eq 3 is `x`; which
// transceivers have an estimate; and for any rig transceiver (a node) its body index or, for an
// environment one, its surveyed position.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/rig.hpp"
#include "core/types.hpp"

namespace comocap::filter {

struct FilterState {
  struct Body {
    uint32_t id;
    int user;  // user index
    int rig_index;
  };
  struct Node {  // any transceiver: body (body >= 0) or environment
    int body = -1;
    Vec3 env_position = Vec3::Zero();
    double env_variance = 0.0;
  };

  std::vector<Body> body;                   // body transceivers, by user, rig order within
  std::vector<Node> node;                   // by rig transceiver index
  std::vector<int> user_first, user_count;  // body range per user index
  Eigen::VectorXd x;                        // [p, v] per body transceiver
  std::vector<unsigned char> initialised;   // per body transceiver

  // The layout of the rig's users and transceivers (x and initialised are sized by allocate()).
  void build(const Rig& rig);
  void allocate();
  size_t users() const { return user_first.size(); }
  int user_of(int b) const { return body[static_cast<size_t>(b)].user; }
  Vec3 node_position(int n) const {
    const Node& d = node[static_cast<size_t>(n)];
    return d.body >= 0 ? Vec3(x.segment<3>(6 * d.body)) : d.env_position;
  }
  bool node_known(int n) const {
    const Node& d = node[static_cast<size_t>(n)];
    return d.body < 0 || initialised[static_cast<size_t>(d.body)];
  }
  // Per user the mean of its initialised transceivers' positions (zero when none); out has one
  // entry per user. No allocation.
  void user_centroids(std::vector<Vec3>* out) const;
};

}  // namespace comocap::filter
