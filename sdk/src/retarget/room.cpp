#include "retarget/room.hpp"

#include <algorithm>
#include <cmath>

namespace comocap::retarget {

Status ContactConfig::validate() const {
  if (!(std::isfinite(contact_distance) && std::isfinite(release_distance) && contact_distance >= 0 &&
        release_distance > contact_distance))
    return Status(COMOCAP_ERROR_CONFIG_INVALID, "retarget contacts: need 0 <= contact_distance < release_distance");
  return Status::ok();
}

int Room::add_person(std::vector<Site> sites, const SolverConfig& config) {
  people_.push_back(std::make_unique<PersonSolver>(std::move(sites), config));
  const size_t pairs = people_.size() * (people_.size() - 1) / 2;
  candidates_.reserve(4 * pairs);
  contacts_.reserve(4 * pairs);
  return static_cast<int>(people_.size()) - 1;
}

int Room::add_avatar(int person, std::unique_ptr<AvatarRetargeter> avatar) {
  avatars_.push_back(Bound{person, -1, std::move(avatar)});
  return static_cast<int>(avatars_.size()) - 1;
}

void Room::find_contacts() {
  candidates_.clear();
  contacts_.clear();
  if (!contact_config_.enabled) return;
  const int n = static_cast<int>(people_.size());
  for (int a = 0; a < n; ++a) {
    if (!people_[a]->calibrated()) continue;
    for (int b = a + 1; b < n; ++b) {
      if (!people_[b]->calibrated()) continue;
      for (int sa = 0; sa < 2; ++sa)
        for (int sb = 0; sb < 2; ++sb) {
          const Vec3& pa = people_[a]->world().position[sa == 0 ? kLeftHand : kRightHand];
          const Vec3& pb = people_[b]->world().position[sb == 0 ? kLeftHand : kRightHand];
          const double d = (pa - pb).norm();
          if (d >= contact_config_.release_distance) continue;
          Contact c;
          c.person_a = a; c.side_a = sa; c.person_b = b; c.side_b = sb;
          c.distance = d;
          const double t = (contact_config_.release_distance - d) /
                           (contact_config_.release_distance - contact_config_.contact_distance);
          const double x = std::clamp(t, 0.0, 1.0);
          c.weight = x * x * (3 - 2 * x);  // smoothstep: no pop when a contact starts or ends
          c.point = 0.5 * (pa + pb);
          candidates_.push_back(c);
        }
    }
  }
  std::sort(candidates_.begin(), candidates_.end(), [](const Contact& x, const Contact& y) { return x.distance < y.distance; });
  for (const Contact& c : candidates_) {
    bool taken = false;
    for (const Contact& k : contacts_) {
      auto uses = [&](int p, int s) { return (k.person_a == p && k.side_a == s) || (k.person_b == p && k.side_b == s); };
      taken |= uses(c.person_a, c.side_a) || uses(c.person_b, c.side_b);
    }
    if (!taken) contacts_.push_back(c);
  }
}

void Room::pose_avatars() {
  for (Bound& b : avatars_) {
    const PersonSolver& p = *people_[b.person];
    if (!p.calibrated()) continue;  // its avatars keep their last (at first: rest) pose
    if (b.shape_version != p.shape_version()) {
      b.retargeter->bind_shape(p.shape());
      b.shape_version = p.shape_version();
    }
    b.retargeter->pose_from(p.world());
  }
  find_contacts();
  for (const Contact& c : contacts_) {
    for (Bound& b : avatars_) {
      int side = -1;
      Vec3 own;
      if (b.person == c.person_a) { side = c.side_a; }
      else if (b.person == c.person_b) { side = c.side_b; }
      else continue;
      own = people_[b.person]->world().position[side == 0 ? kLeftHand : kRightHand];
      // The contact point plus this person's half of the tracked separation.
      const Vec3 target = c.point + (own - c.point);
      b.retargeter->reach(side, target, c.weight);
    }
  }
  for (Bound& b : avatars_)
    if (people_[b.person]->calibrated()) b.retargeter->update_skinning();
}

}  // namespace comocap::retarget
