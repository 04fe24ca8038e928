// The rig: users, the transceivers they wear, and the transceivers fixed in the room.
#pragma once

#include <string>
#include <unordered_map>
#include <vector>

#include "core/status.hpp"
#include "core/types.hpp"

namespace comocap {

struct UserDesc {
  uint32_t id = 0;
  std::string name;
};

struct TransceiverDesc {
  uint32_t id = 0;
  uint32_t user = kEnvironmentUser;  // wearer, or kEnvironmentUser for a fixed one
  std::string name;
  Vec3 position = Vec3::Zero();  // environment: surveyed position
  double position_sigma = 0.0;   // environment: per-axis std. dev.
  bool is_environment() const { return user == kEnvironmentUser; }
};

class Rig {
 public:
  // Both refuse (COMOCAP_ERROR_RIG_INVALID) past limits::kMaxUsers users,
  // limits::kMaxTransceiversPerUser body transceivers of one user, limits::kMaxTransceivers in all.
  Status add_user(UserDesc user);
  Status add_transceiver(TransceiverDesc transceiver);
  // Checks that the rig can be tracked: users with transceivers, at least one environment one.
  Status validate() const;

  const std::vector<UserDesc>& users() const { return users_; }
  const std::vector<TransceiverDesc>& transceivers() const { return transceivers_; }
  // Index into transceivers(), or -1.
  int transceiver_index(uint32_t id) const;
  int user_index(uint32_t id) const;
  size_t environment_count() const;
  size_t body_count() const;

 private:
  std::vector<UserDesc> users_;
  std::vector<TransceiverDesc> transceivers_;
  std::unordered_map<uint32_t, int> transceiver_by_id_;
  std::unordered_map<uint32_t, int> user_by_id_;
  std::vector<uint32_t> user_transceivers_;  // body transceivers per user index
};

// Loads a rig from JSON text (see docs/rig-format.md). `origin` names the source in errors.
// load_rig_json refuses a file over limits::kMaxRigFileBytes before reading it.
Status parse_rig_json(const std::string& text, const std::string& origin, Rig* rig);
Status load_rig_json(const std::string& path, Rig* rig);
std::string rig_to_json(const Rig& rig);

}  // namespace comocap
