#include "filter/filter_state.hpp"

namespace comocap::filter {

void FilterState::build(const Rig& rig) {
  const auto& users = rig.users();
  const auto& trs = rig.transceivers();
  node.assign(trs.size(), Node());
  user_first.assign(users.size(), 0);
  user_count.assign(users.size(), 0);
  // Body transceivers grouped by user (users in rig order, transceivers in rig order within).
  std::vector<int> user_of_tr(trs.size(), -1);
  for (size_t i = 0; i < trs.size(); ++i) {
    if (!trs[i].is_environment()) {
      user_of_tr[i] = rig.user_index(trs[i].user);
      ++user_count[static_cast<size_t>(user_of_tr[i])];
    }
  }
  for (size_t u = 1; u < users.size(); ++u) user_first[u] = user_first[u - 1] + user_count[u - 1];
  body.resize(rig.body_count());
  {
    std::vector<int> fill(user_first);
    for (size_t i = 0; i < trs.size(); ++i) {
      if (user_of_tr[i] < 0) continue;
      const int b = fill[static_cast<size_t>(user_of_tr[i])]++;
      node[i].body = b;
      body[static_cast<size_t>(b)] = {trs[i].id, user_of_tr[i], static_cast<int>(i)};
    }
  }
  for (size_t i = 0; i < trs.size(); ++i) {
    if (!trs[i].is_environment()) continue;
    node[i].env_position = trs[i].position;
    node[i].env_variance = trs[i].position_sigma * trs[i].position_sigma;
  }
}

void FilterState::allocate() {
  x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(6 * body.size()));
  initialised.assign(body.size(), 0);
}

void FilterState::user_centroids(std::vector<Vec3>* out) const {
  for (size_t v = 0; v < user_first.size(); ++v) {
    Vec3 c = Vec3::Zero();
    int n = 0;
    for (int k = 0; k < user_count[v]; ++k) {
      const int b = user_first[v] + k;
      if (!initialised[static_cast<size_t>(b)]) continue;
      c += x.segment<3>(6 * b);
      ++n;
    }
    (*out)[v] = n ? Vec3(c / n) : Vec3::Zero();
  }
}

}  // namespace comocap::filter
