// Several people in one room: a person solver per user, avatars bound to them, and contacts.
//
// Each frame the caller solves every person (person(i).solve(...)), then pose_avatars():
//   1. every avatar takes its person's pose (AvatarRetargeter::pose_from), re-binding first if the
//      person's shape was refined;
//   2. contacts: for every two people, hands closer than release_distance pair up (closest first,
//      each hand once); the tracked contact point is their midpoint. Every avatar of either person
//      reaches its hand to the contact point plus its own half of the tracked separation, by
//      two-bone IK, with a weight that rises from 0 at release_distance to 1 at contact_distance;
//      so the avatars' hands meet where the people's do, whatever their arm lengths;
//   3. skinning matrices.
// No allocation per frame once the people and avatars are added.
#pragma once

#include <memory>
#include <vector>

#include "retarget/avatar_retargeter.hpp"
#include "retarget/person_solver.hpp"

namespace comocap::retarget {

struct ContactConfig {
  bool enabled = true;
  double contact_distance = 0.20;  // m: full contact at or below this tracked hand distance
  double release_distance = 0.35;  // m: no contact at or above
  Status validate() const;
};

struct Contact {
  int person_a = -1, side_a = 0, person_b = -1, side_b = 0;  // side 0 left hand, 1 right hand
  double distance = 0;   // tracked hand distance
  double weight = 0;     // 0..1
  Vec3 point = Vec3::Zero();
};

class Room {
 public:
  explicit Room(const ContactConfig& contacts = ContactConfig()) : contact_config_(contacts) {}

  int add_person(std::vector<Site> sites, const SolverConfig& config = SolverConfig());
  // The avatar follows person `person`; returns its index.
  int add_avatar(int person, std::unique_ptr<AvatarRetargeter> avatar);
  // Removes an avatar; the indices of later avatars fall by one.
  void remove_avatar(int i) { avatars_.erase(avatars_.begin() + i); }
  size_t person_count() const { return people_.size(); }
  size_t avatar_count() const { return avatars_.size(); }
  PersonSolver& person(int i) { return *people_[i]; }
  const PersonSolver& person(int i) const { return *people_[i]; }
  AvatarRetargeter& avatar(int i) { return *avatars_[i].retargeter; }
  int avatar_person(int i) const { return avatars_[i].person; }
  void set_contact_config(const ContactConfig& c) { contact_config_ = c; }

  void pose_avatars();
  const std::vector<Contact>& contacts() const { return contacts_; }

 private:
  struct Bound {
    int person;
    int shape_version;
    std::unique_ptr<AvatarRetargeter> retargeter;
  };
  void find_contacts();
  ContactConfig contact_config_;
  std::vector<std::unique_ptr<PersonSolver>> people_;
  std::vector<Bound> avatars_;
  std::vector<Contact> candidates_, contacts_;  // capacity reserved as people are added
};

}  // namespace comocap::retarget
