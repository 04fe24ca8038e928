#include "core/rig.hpp"

#include "core/json_depth.hpp"
#include "core/limits.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace comocap {

Status Rig::add_user(UserDesc user) {
  if (user.id == kEnvironmentUser) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, "user id 0xFFFFFFFF is reserved for the environment"};
  }
  if (user_by_id_.count(user.id)) {
    return {COMOCAP_ERROR_DUPLICATE_ID, "user id " + std::to_string(user.id) + " already exists"};
  }
  if (users_.size() >= limits::kMaxUsers) {
    return {COMOCAP_ERROR_RIG_INVALID, "user " + std::to_string(user.id) + ": the rig has " +
                                           std::to_string(users_.size()) + " users already, at most " +
                                           std::to_string(limits::kMaxUsers) + " (limits::kMaxUsers)"};
  }
  user_by_id_[user.id] = static_cast<int>(users_.size());
  users_.push_back(std::move(user));
  user_transceivers_.push_back(0);
  return Status::ok();
}

Status Rig::add_transceiver(TransceiverDesc t) {
  if (transceiver_by_id_.count(t.id)) {
    return {COMOCAP_ERROR_DUPLICATE_ID,
            "transceiver id " + std::to_string(t.id) + " already exists"};
  }
  if (!t.is_environment() && !user_by_id_.count(t.user)) {
    return {COMOCAP_ERROR_UNKNOWN_ID, "transceiver " + std::to_string(t.id) + " names user " +
                                          std::to_string(t.user) + ", which the rig does not have"};
  }
  if (!t.position.allFinite() || !std::isfinite(t.position_sigma)) {
    return {COMOCAP_ERROR_NOT_FINITE,
            "transceiver " + std::to_string(t.id) + " has a non-finite position or sigma"};
  }
  if (t.position_sigma < 0.0 || t.position_sigma > 10.0) {
    return {COMOCAP_ERROR_SIGMA_INVALID, "transceiver " + std::to_string(t.id) +
                                             " position sigma must lie in [0, 10] m"};
  }
  if (transceivers_.size() >= limits::kMaxTransceivers) {
    return {COMOCAP_ERROR_RIG_INVALID, "transceiver " + std::to_string(t.id) + ": the rig has " +
                                           std::to_string(transceivers_.size()) + " transceivers already, at most " +
                                           std::to_string(limits::kMaxTransceivers) + " (limits::kMaxTransceivers)"};
  }
  if (!t.is_environment()) {
    uint32_t& worn = user_transceivers_[static_cast<size_t>(user_by_id_[t.user])];
    if (worn >= limits::kMaxTransceiversPerUser) {
      return {COMOCAP_ERROR_RIG_INVALID, "transceiver " + std::to_string(t.id) + ": user " + std::to_string(t.user) +
                                             " wears " + std::to_string(worn) + " transceivers already, at most " +
                                             std::to_string(limits::kMaxTransceiversPerUser) +
                                             " per user (limits::kMaxTransceiversPerUser)"};
    }
    ++worn;
  }
  transceiver_by_id_[t.id] = static_cast<int>(transceivers_.size());
  transceivers_.push_back(std::move(t));
  return Status::ok();
}

Status Rig::validate() const {
  if (users_.empty()) return {COMOCAP_ERROR_RIG_INVALID, "the rig has no user"};
  if (environment_count() == 0) {
    return {COMOCAP_ERROR_NO_ENVIRONMENT,
            "the rig has no environment transceiver: nothing ties the users to the room"};
  }
  for (size_t u = 0; u < users_.size(); ++u) {
    if (user_transceivers_[u] == 0) {
      return {COMOCAP_ERROR_RIG_INVALID,
              "user " + std::to_string(users_[u].id) + " wears no transceiver"};
    }
  }
  return Status::ok();
}

int Rig::transceiver_index(uint32_t id) const {
  auto it = transceiver_by_id_.find(id);
  return it == transceiver_by_id_.end() ? -1 : it->second;
}

int Rig::user_index(uint32_t id) const {
  auto it = user_by_id_.find(id);
  return it == user_by_id_.end() ? -1 : it->second;
}

size_t Rig::environment_count() const {
  size_t n = 0;
  for (const auto& t : transceivers_) n += t.is_environment() ? 1 : 0;
  return n;
}

size_t Rig::body_count() const { return transceivers_.size() - environment_count(); }

namespace {

Status parse_error(const std::string& origin, const std::string& what) {
  return {COMOCAP_ERROR_PARSE, origin + ": " + what};
}

Status read_id(const nlohmann::json& j, const std::string& origin, const std::string& where,
               uint32_t* out) {
  if (!j.contains("id") || !j["id"].is_number_unsigned() || j["id"].get<uint64_t>() >= kEnvironmentUser) {
    return parse_error(origin, where + ": \"id\" must be an unsigned integer below 4294967295");
  }
  *out = j["id"].get<uint32_t>();
  return Status::ok();
}

// A rig rule broken in a file (a duplicate id, a bad sigma...): keep its code, say where.
Status located(const std::string& origin, const std::string& where, Status s) {
  if (s) return s;
  return {s.code(), origin + ": " + where + ": " + s.message()};
}

}  // namespace

Status parse_rig_json(const std::string& text, const std::string& origin, Rig* rig) {
  // Nesting is checked first: copies, comparisons and dumps of a nlohmann value recurse.
  COMOCAP_RETURN_IF_ERROR(check_json_depth(text, origin, COMOCAP_ERROR_PARSE));
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded()) return parse_error(origin, "not valid JSON");
  if (!doc.is_object()) return parse_error(origin, "the top level must be an object");
  Rig built;
  if (!doc.contains("users") || !doc["users"].is_array()) {
    return parse_error(origin, "\"users\" must be an array");
  }
  size_t ui = 0;
  for (const auto& ju : doc["users"]) {
    std::string where = "users[" + std::to_string(ui++) + "]";
    if (!ju.is_object()) return parse_error(origin, where + " must be an object");
    UserDesc u;
    COMOCAP_RETURN_IF_ERROR(read_id(ju, origin, where, &u.id));
    if (ju.contains("name") && ju["name"].is_string()) u.name = ju["name"].get<std::string>();
    uint32_t uid = u.id;
    COMOCAP_RETURN_IF_ERROR(located(origin, where, built.add_user(std::move(u))));
    if (!ju.contains("transceivers") || !ju["transceivers"].is_array()) {
      return parse_error(origin, where + ": \"transceivers\" must be an array");
    }
    size_t ti = 0;
    for (const auto& jt : ju["transceivers"]) {
      std::string twhere = where + ".transceivers[" + std::to_string(ti++) + "]";
      if (!jt.is_object()) return parse_error(origin, twhere + " must be an object");
      TransceiverDesc t;
      COMOCAP_RETURN_IF_ERROR(read_id(jt, origin, twhere, &t.id));
      t.user = uid;
      if (jt.contains("name") && jt["name"].is_string()) t.name = jt["name"].get<std::string>();
      COMOCAP_RETURN_IF_ERROR(located(origin, twhere, built.add_transceiver(std::move(t))));
    }
  }
  if (doc.contains("environment")) {
    if (!doc["environment"].is_array()) return parse_error(origin, "\"environment\" must be an array");
    size_t ei = 0;
    for (const auto& je : doc["environment"]) {
      std::string where = "environment[" + std::to_string(ei++) + "]";
      if (!je.is_object()) return parse_error(origin, where + " must be an object");
      TransceiverDesc t;
      COMOCAP_RETURN_IF_ERROR(read_id(je, origin, where, &t.id));
      t.user = kEnvironmentUser;
      if (je.contains("name") && je["name"].is_string()) t.name = je["name"].get<std::string>();
      const auto& p = je.contains("position") ? je["position"] : nlohmann::json();
      if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number()) {
        return parse_error(origin, where + ": \"position\" must be an array of 3 numbers");
      }
      t.position = Vec3(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      if (je.contains("sigma")) {
        if (!je["sigma"].is_number()) return parse_error(origin, where + ": \"sigma\" must be a number");
        t.position_sigma = je["sigma"].get<double>();
      }
      COMOCAP_RETURN_IF_ERROR(located(origin, where, built.add_transceiver(std::move(t))));
    }
  }
  *rig = std::move(built);
  return Status::ok();
}

Status load_rig_json(const std::string& path, Rig* rig) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return {COMOCAP_ERROR_FILE_IO, path + ": cannot open"};
  const std::streamoff size = in.tellg();
  if (size > static_cast<std::streamoff>(limits::kMaxRigFileBytes)) {
    return {COMOCAP_ERROR_RIG_INVALID, path + ": the file has " + std::to_string(size) + " bytes, at most " +
                                           std::to_string(limits::kMaxRigFileBytes) + " (limits::kMaxRigFileBytes)"};
  }
  in.seekg(0);
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_rig_json(ss.str(), path, rig);
}

std::string rig_to_json(const Rig& rig) {
  nlohmann::json doc;
  doc["users"] = nlohmann::json::array();
  for (const auto& u : rig.users()) {
    nlohmann::json ju{{"id", u.id}, {"name", u.name}, {"transceivers", nlohmann::json::array()}};
    for (const auto& t : rig.transceivers()) {
      if (t.user == u.id) ju["transceivers"].push_back({{"id", t.id}, {"name", t.name}});
    }
    doc["users"].push_back(ju);
  }
  doc["environment"] = nlohmann::json::array();
  for (const auto& t : rig.transceivers()) {
    if (!t.is_environment()) continue;
    doc["environment"].push_back({{"id", t.id},
                                  {"name", t.name},
                                  {"position", {t.position.x(), t.position.y(), t.position.z()}},
                                  {"sigma", t.position_sigma}});
  }
  return doc.dump(2);
}

}  // namespace comocap
