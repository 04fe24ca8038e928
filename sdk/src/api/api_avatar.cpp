// C entry points of comocap_avatar.h: avatars (import) and retargeting (person solver, avatar
// posing, contacts) on a tracker. Every function goes through guard(); nothing throws across.
#include "comocap/comocap_avatar.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <vector>

#include "api/api_internal.hpp"
#include "avatar/gltf_import.hpp"
#include "retarget/room.hpp"

using comocap::Status;
using comocap::api::guard;
using comocap::api::invalid_message;
using comocap::api::publish;
using comocap::api::resolve;
using comocap::api::retire;
using comocap::api::TrackerObject;
namespace avatar = comocap::avatar;
namespace retarget = comocap::retarget;

namespace {

struct RetargetObject;

struct AvatarObject : comocap::api::HandleBase {
  static constexpr comocap::handles::Kind kKind = comocap::handles::Kind::kAvatar;
  using Handle = comocap_avatar;
  bool loaded = false;
  avatar::Model model;
  RetargetObject* bound = nullptr;  // the retarget it is bound to (which lists it in its avatars)
  uint32_t user_id = 0;
  // The latest pose, sized at load.
  std::vector<float> rotations, translations, world;
  std::vector<std::vector<float>> skinning;
};

struct RetargetObject : comocap::api::HandleBase {
  static constexpr comocap::handles::Kind kKind = comocap::handles::Kind::kRetarget;
  using Handle = comocap_retarget;
  comocap_tracker tracker = nullptr;  // a handle, resolved at each call: a destroyed tracker is refused
  comocap_retarget_config config{};
  retarget::Room room;
  struct User {
    uint32_t user_id = 0;
    int person = -1;
    std::vector<uint32_t> ids;                  // transceivers, in site order
    std::vector<retarget::Observation> obs;     // per frame, sized once
    std::vector<retarget::Observation> window;  // calibration frames
    int window_frames = 0;
  };
  std::vector<User> users;
  std::map<uint32_t, retarget::Site> custom_sites;  // by transceiver id
  std::vector<AvatarObject*> avatars;              // in room avatar order
};

constexpr const char* kTrackerGone = "the retarget's tracker was destroyed (destroy the retarget first)";

comocap_result bad_type(comocap::api::HandleBase* h, const char* what) {
  return h->fail(COMOCAP_ERROR_STRUCTURE_TYPE, std::string(what) + " has the wrong structure type tag");
}

// Two-call idiom: 0 capacity asks for the count; too small a capacity is an error with the count.
bool size_ok(comocap::api::HandleBase* h, uint32_t capacity, size_t needed, uint32_t* out_count, comocap_result* result) {
  if (out_count) *out_count = static_cast<uint32_t>(needed);
  if (capacity == 0) {
    *result = h->ok();
    return false;
  }
  if (capacity < needed) {
    *result = h->fail(COMOCAP_ERROR_SIZE_INSUFFICIENT, "capacity " + std::to_string(capacity) + " is less than the " +
                                                           std::to_string(needed) + " needed");
    return false;
  }
  return true;
}

void copy_pose(const retarget::AvatarRetargeter& r, AvatarObject* a) {
  for (size_t n = 0; n < r.node_count(); ++n) {
    const auto& q = r.local_rotation(n);
    const auto& t = r.local_translation(n);
    float* rot = &a->rotations[4 * n];
    rot[0] = float(q.x()); rot[1] = float(q.y()); rot[2] = float(q.z()); rot[3] = float(q.w());
    for (int k = 0; k < 3; ++k) a->translations[3 * n + k] = float(t[k]);
    const Eigen::Matrix4f w = r.world_matrix(n).cast<float>();
    std::copy(w.data(), w.data() + 16, &a->world[16 * n]);
  }
  for (size_t s = 0; s < r.skin_count(); ++s)
    for (size_t j = 0; j < r.skinning(s).size(); ++j)
      std::copy(r.skinning(s)[j].data(), r.skinning(s)[j].data() + 16, &a->skinning[s][16 * j]);
}

void unbind(AvatarObject* a) {
  RetargetObject* r = a->bound;
  if (!r) return;
  auto it = std::find(r->avatars.begin(), r->avatars.end(), a);
  if (it != r->avatars.end()) {
    r->room.remove_avatar(static_cast<int>(it - r->avatars.begin()));
    r->avatars.erase(it);
  }
  a->bound = nullptr;
}

// Default sites by transceiver name; custom ones override.
bool site_for(const RetargetObject* r, const comocap::TransceiverDesc& t, retarget::Site* out) {
  auto it = r->custom_sites.find(t.id);
  if (it != r->custom_sites.end()) {
    *out = it->second;
    return true;
  }
  const std::vector<retarget::Site> defaults = retarget::default_sites();
  const size_t slash = t.name.rfind('/');  // "user/site" names (the simulator's) use the last part
  const int i = retarget::site_index(defaults, slash == std::string::npos ? t.name : t.name.substr(slash + 1));
  if (i < 0) return false;
  *out = defaults[i];
  return true;
}

}  // namespace

extern "C" {

/* ---- avatars -------------------------------------------------------------------------------- */

COMOCAP_API comocap_result comocap_avatar_create(comocap_avatar* out_avatar) {
  return comocap::api::thread_call([&](comocap::api::HandleBase& slot) {
    if (out_avatar == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_avatar is NULL");
    *out_avatar = nullptr;
    *out_avatar = publish(std::make_unique<AvatarObject>());
    return *out_avatar ? slot.ok() : slot.fail(COMOCAP_ERROR_OUT_OF_MEMORY, comocap::api::kHandleTableFull);
  });
}

COMOCAP_API comocap_result comocap_internal_avatar_model(comocap_avatar a_h, const void** out_model) {
  if (out_model == nullptr) return COMOCAP_ERROR_INVALID_ARGUMENT;
  *out_model = nullptr;
  const AvatarObject* a = resolve<AvatarObject>(a_h);
  if (a == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (!a->loaded) return COMOCAP_ERROR_CALL_ORDER;
  *out_model = &a->model;
  return COMOCAP_SUCCESS;
}

COMOCAP_API void comocap_avatar_destroy(comocap_avatar a_h) {
  std::unique_ptr<AvatarObject> a = retire<AvatarObject>(a_h);
  if (a) unbind(a.get());
}

COMOCAP_API const char* comocap_avatar_last_error(comocap_avatar a_h) {
  const AvatarObject* a = resolve<AvatarObject>(a_h);
  return a ? a->last_error.c_str() : invalid_message<AvatarObject>(a_h);
}

COMOCAP_API comocap_result comocap_avatar_load(comocap_avatar a_h, const comocap_avatar_load_info* info) {
  AvatarObject* a = resolve<AvatarObject>(a_h);
  if (a == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(a, [&] {
    if (info == nullptr || info->path == nullptr) return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "info or info->path is NULL");
    if (info->type != COMOCAP_TYPE_AVATAR_LOAD_INFO) return bad_type(a, "comocap_avatar_load_info");
    if (a->loaded) return a->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is already loaded (create another)");
    avatar::ImportOptions options;
    if (info->bone_map_path) options.bone_map_path = info->bone_map_path;
    avatar::Model model;
    Status s = avatar::load_avatar(info->path, options, &model);
    if (!s) return a->fail(s);
    // Rest pose as the first pose.
    std::unique_ptr<retarget::AvatarRetargeter> r;
    const size_t n = model.nodes.size();
    a->rotations.assign(4 * n, 0.f);
    a->translations.assign(3 * n, 0.f);
    a->world.assign(16 * n, 0.f);
    a->skinning.clear();
    for (const auto& skin : model.skins) a->skinning.emplace_back(16 * skin.joints.size(), 0.f);
    s = retarget::AvatarRetargeter::create(model, &r);
    if (!s) return a->fail(s);
    r->update_skinning();
    a->model = std::move(model);
    copy_pose(*r, a);
    a->loaded = true;
    return a->ok();
  });
}

COMOCAP_API comocap_result comocap_avatar_get_nodes(comocap_avatar a_h, uint32_t capacity, uint32_t* out_count,
                                                    comocap_avatar_node_info* out) {
  AvatarObject* a = resolve<AvatarObject>(a_h);
  if (a == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(a, [&] {
    if (!a->loaded) return a->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is not loaded");
    comocap_result r;
    if (!size_ok(a, capacity, a->model.nodes.size(), out_count, &r)) return r;
    if (out == nullptr) return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_nodes is NULL");
    for (size_t i = 0; i < a->model.nodes.size(); ++i)
      if (out[i].type != COMOCAP_TYPE_AVATAR_NODE_INFO) return bad_type(a, "comocap_avatar_node_info");
    for (size_t i = 0; i < a->model.nodes.size(); ++i) {
      const avatar::Node& n = a->model.nodes[i];
      comocap_avatar_node_info& o = out[i];
      o.name = n.name.c_str();
      o.parent = n.parent;
      o.human_bone = -1;
      for (int b = 0; b < COMOCAP_BONE_COUNT; ++b)
        if (a->model.humanoid[b] == static_cast<int>(i)) o.human_bone = b;
      for (int k = 0; k < 3; ++k) {
        o.rest_translation[k] = float(n.translation[k]);
        o.rest_scale[k] = float(n.scale[k]);
      }
      o.rest_rotation[0] = float(n.rotation.x()); o.rest_rotation[1] = float(n.rotation.y());
      o.rest_rotation[2] = float(n.rotation.z()); o.rest_rotation[3] = float(n.rotation.w());
    }
    return a->ok();
  });
}

COMOCAP_API comocap_result comocap_avatar_get_bone_node(comocap_avatar a_h, comocap_human_bone bone, int32_t* out_node) {
  AvatarObject* a = resolve<AvatarObject>(a_h);
  if (a == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(a, [&] {
    if (!a->loaded) return a->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is not loaded");
    if (out_node == nullptr || bone < 0 || bone >= COMOCAP_BONE_COUNT)
      return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_node is NULL or the bone is out of range");
    *out_node = a->model.humanoid[bone];
    return a->ok();
  });
}

COMOCAP_API comocap_result comocap_avatar_get_skin_count(comocap_avatar a_h, uint32_t* out_count) {
  AvatarObject* a = resolve<AvatarObject>(a_h);
  if (a == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (out_count == nullptr) return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_count is NULL");
  if (!a->loaded) return a->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is not loaded");
  *out_count = static_cast<uint32_t>(a->model.skins.size());
  return a->ok();
}

COMOCAP_API comocap_result comocap_avatar_get_skin_joints(comocap_avatar a_h, uint32_t skin, uint32_t capacity,
                                                          uint32_t* out_count, int32_t* out_nodes) {
  AvatarObject* a = resolve<AvatarObject>(a_h);
  if (a == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(a, [&] {
    if (!a->loaded) return a->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is not loaded");
    if (skin >= a->model.skins.size()) return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "skin " + std::to_string(skin) + " does not exist");
    const auto& joints = a->model.skins[skin].joints;
    comocap_result r;
    if (!size_ok(a, capacity, joints.size(), out_count, &r)) return r;
    if (out_nodes == nullptr) return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_nodes is NULL");
    std::copy(joints.begin(), joints.end(), out_nodes);
    return a->ok();
  });
}

COMOCAP_API comocap_result comocap_avatar_get_local_transforms(comocap_avatar a_h, uint32_t capacity, uint32_t* out_count,
                                                               float* out_rotations, float* out_translations) {
  AvatarObject* a = resolve<AvatarObject>(a_h);
  if (a == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(a, [&] {
    if (!a->loaded) return a->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is not loaded");
    comocap_result r;
    if (!size_ok(a, capacity, a->model.nodes.size(), out_count, &r)) return r;
    if (out_rotations == nullptr) return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_rotations is NULL");
    std::copy(a->rotations.begin(), a->rotations.end(), out_rotations);
    if (out_translations) std::copy(a->translations.begin(), a->translations.end(), out_translations);
    return a->ok();
  });
}

COMOCAP_API comocap_result comocap_avatar_get_world_matrices(comocap_avatar a_h, uint32_t capacity, uint32_t* out_count,
                                                             float* out_matrices) {
  AvatarObject* a = resolve<AvatarObject>(a_h);
  if (a == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(a, [&] {
    if (!a->loaded) return a->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is not loaded");
    comocap_result r;
    if (!size_ok(a, capacity, a->model.nodes.size(), out_count, &r)) return r;
    if (out_matrices == nullptr) return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_matrices is NULL");
    std::copy(a->world.begin(), a->world.end(), out_matrices);
    return a->ok();
  });
}

COMOCAP_API comocap_result comocap_avatar_get_skinning_matrices(comocap_avatar a_h, uint32_t skin, uint32_t capacity,
                                                                uint32_t* out_count, float* out_matrices) {
  AvatarObject* a = resolve<AvatarObject>(a_h);
  if (a == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(a, [&] {
    if (!a->loaded) return a->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is not loaded");
    if (skin >= a->skinning.size()) return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "skin " + std::to_string(skin) + " does not exist");
    comocap_result r;
    if (!size_ok(a, capacity, a->skinning[skin].size() / 16, out_count, &r)) return r;
    if (out_matrices == nullptr) return a->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_matrices is NULL");
    std::copy(a->skinning[skin].begin(), a->skinning[skin].end(), out_matrices);
    return a->ok();
  });
}

/* ---- retargeting ---------------------------------------------------------------------------- */

COMOCAP_API comocap_result comocap_retarget_create(comocap_tracker tracker_h, const comocap_retarget_config* config,
                                                   comocap_retarget* out) {
  return comocap::api::thread_call([&](comocap::api::HandleBase& slot) {
    if (out == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_retarget is NULL");
    *out = nullptr;
    TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
    if (tracker == nullptr) return slot.fail(COMOCAP_ERROR_HANDLE_INVALID, invalid_message<TrackerObject>(tracker_h));
    const comocap_retarget_config defaults = COMOCAP_RETARGET_CONFIG_INIT;
    const comocap_retarget_config& c = config ? *config : defaults;
    if (c.type != COMOCAP_TYPE_RETARGET_CONFIG) return bad_type(&slot, "comocap_retarget_config");
    retarget::ContactConfig contacts;
    contacts.enabled = c.contacts != 0;
    contacts.contact_distance = c.contact_distance;
    contacts.release_distance = c.release_distance;
    Status s = contacts.validate();
    if (!s) return slot.fail(s);
    if (c.calibration_frames < 1 || c.calibration_frames > 10000 || c.iterations < 1 || c.iterations > 100)
      return slot.fail(COMOCAP_ERROR_CONFIG_INVALID, "retarget: calibration_frames must be 1..10000 and iterations 1..100");
    auto r = std::make_unique<RetargetObject>();
    r->tracker = tracker_h;
    r->config = c;
    r->room.set_contact_config(contacts);
    *out = publish(std::move(r));
    if (*out == nullptr) return slot.fail(COMOCAP_ERROR_OUT_OF_MEMORY, comocap::api::kHandleTableFull);
    return slot.ok();
  });
}

COMOCAP_API void comocap_retarget_destroy(comocap_retarget r_h) {
  std::unique_ptr<RetargetObject> r = retire<RetargetObject>(r_h);
  if (r)
    for (AvatarObject* a : r->avatars) a->bound = nullptr;
}

COMOCAP_API const char* comocap_retarget_last_error(comocap_retarget r_h) {
  const RetargetObject* r = resolve<RetargetObject>(r_h);
  return r ? r->last_error.c_str() : invalid_message<RetargetObject>(r_h);
}

COMOCAP_API comocap_result comocap_retarget_set_site(comocap_retarget r_h, uint32_t id, const comocap_retarget_site* site) {
  RetargetObject* r = resolve<RetargetObject>(r_h);
  if (r == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(r, [&] {
    if (site == nullptr) return r->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "site is NULL");
    if (site->type != COMOCAP_TYPE_RETARGET_SITE) return bad_type(r, "comocap_retarget_site");
    const comocap::filter::Tracker* tracker = comocap::api::tracker_of(r->tracker);
    if (tracker == nullptr) return r->fail(COMOCAP_ERROR_HANDLE_INVALID, kTrackerGone);
    const comocap::Rig& rig = tracker->rig();
    const int ti = rig.transceiver_index(id);
    if (ti < 0) return r->fail(COMOCAP_ERROR_UNKNOWN_ID, "transceiver " + std::to_string(id) + " is not in the rig");
    const comocap::TransceiverDesc& t = rig.transceivers()[ti];
    if (t.is_environment()) return r->fail(COMOCAP_ERROR_NOT_BODY_TRANSCEIVER, "transceiver " + std::to_string(id) + " is fixed in the room");
    for (const auto& u : r->users)
      if (u.user_id == t.user) return r->fail(COMOCAP_ERROR_CALL_ORDER, "user " + std::to_string(t.user) + " is already bound");
    const int joint = (site->bone >= 0 && site->bone < COMOCAP_BONE_COUNT) ? retarget::joint_for_bone(static_cast<avatar::HumanBone>(site->bone)) : -1;
    if (joint < 0) return r->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "site bone " + std::to_string(site->bone) + " cannot carry a transceiver");
    if (!std::isfinite(site->offset[0]) || !std::isfinite(site->offset[1]) || !std::isfinite(site->offset[2]) ||
        !std::isfinite(site->offset_sigma))
      return r->fail(COMOCAP_ERROR_NOT_FINITE, "site offset or sigma is not finite");
    if (!(site->offset_sigma > 0) || site->offset_sigma > 1.0)
      return r->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "site offset_sigma must be in (0, 1] m");
    retarget::Site s;
    s.name = t.name.empty() ? "transceiver " + std::to_string(id) : t.name;
    s.joint = joint;
    s.offset = comocap::Vec3(site->offset[0], site->offset[1], site->offset[2]);
    s.offset_sigma = site->offset_sigma;
    r->custom_sites[id] = s;
    return r->ok();
  });
}

COMOCAP_API comocap_result comocap_retarget_bind(comocap_retarget r_h, comocap_avatar a_h, uint32_t user_id) {
  RetargetObject* r = resolve<RetargetObject>(r_h);
  if (r == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  AvatarObject* a = resolve<AvatarObject>(a_h);
  return guard(r, [&] {
    if (a == nullptr) return r->fail(COMOCAP_ERROR_HANDLE_INVALID, invalid_message<AvatarObject>(a_h));
    const comocap::filter::Tracker* tracker = comocap::api::tracker_of(r->tracker);
    if (tracker == nullptr) return r->fail(COMOCAP_ERROR_HANDLE_INVALID, kTrackerGone);
    if (!a->loaded) return r->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is not loaded");
    if (a->bound) return r->fail(COMOCAP_ERROR_CALL_ORDER, "the avatar is already bound");
    const comocap::Rig& rig = tracker->rig();
    if (rig.user_index(user_id) < 0) return r->fail(COMOCAP_ERROR_UNKNOWN_ID, "user " + std::to_string(user_id) + " is not in the rig");
    std::unique_ptr<retarget::AvatarRetargeter> posed;
    Status s = retarget::AvatarRetargeter::create(a->model, &posed);
    if (!s) return r->fail(s);
    auto user = std::find_if(r->users.begin(), r->users.end(), [&](const auto& u) { return u.user_id == user_id; });
    int person = -1;
    if (user == r->users.end()) {
      RetargetObject::User u;
      u.user_id = user_id;
      std::vector<retarget::Site> sites;
      std::vector<std::string> unknown;
      for (const auto& t : rig.transceivers()) {
        if (t.user != user_id) continue;
        retarget::Site site;
        if (site_for(r, t, &site)) {
          sites.push_back(site);
          u.ids.push_back(t.id);
        } else {
          unknown.push_back(t.name.empty() ? std::to_string(t.id) : t.name);
        }
      }
      if (sites.size() < 4)
        return r->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "user " + std::to_string(user_id) + " wears " + std::to_string(sites.size()) +
                                                           " transceivers at known sites (at least 4 needed; name them as in "
                                                           "comocap_retarget_create or use comocap_retarget_set_site)");
      retarget::SolverConfig sc;
      sc.iterations = static_cast<int>(r->config.iterations);
      u.obs.resize(sites.size());
      u.person = r->room.add_person(std::move(sites), sc);
      person = u.person;
      r->users.push_back(std::move(u));
    } else {
      person = user->person;
    }
    r->room.add_avatar(person, std::move(posed));
    r->avatars.push_back(a);
    a->bound = r;
    a->user_id = user_id;
    return r->ok();
  });
}

COMOCAP_API comocap_result comocap_retarget_update(comocap_retarget r_h) {
  RetargetObject* r = resolve<RetargetObject>(r_h);
  if (r == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(r, [&] {
    const comocap::filter::Tracker* tracker = comocap::api::tracker_of(r->tracker);
    if (tracker == nullptr) return r->fail(COMOCAP_ERROR_HANDLE_INVALID, kTrackerGone);
    bool all = true;
    for (auto& u : r->users) {
      bool complete = true;
      for (size_t i = 0; i < u.ids.size(); ++i) {
        comocap::filter::TransceiverEstimate e;
        retarget::Observation& o = u.obs[i];
        o.valid = tracker->estimate(u.ids[i], &e) && e.initialised;
        o.position = e.position;
        o.covariance = e.covariance;
        complete &= o.valid;
      }
      retarget::PersonSolver& p = r->room.person(u.person);
      if (!p.calibrated()) {
        all = false;
        if (!complete) continue;
        u.window.insert(u.window.end(), u.obs.begin(), u.obs.end());
        if (++u.window_frames < static_cast<int>(r->config.calibration_frames)) continue;
        Status s = p.calibrate(u.window, u.window_frames);
        u.window.clear();
        u.window_frames = 0;
        if (!s) return r->fail(s.code(), "user " + std::to_string(u.user_id) + ": " + s.message() + " (calibration starts again)");
        std::vector<retarget::Observation>().swap(u.window);
        continue;
      }
      Status s = p.solve(u.obs.data());
      if (!s) return r->fail(s);
    }
    r->room.pose_avatars();
    for (size_t i = 0; i < r->avatars.size(); ++i)
      if (r->room.person(r->room.avatar_person(static_cast<int>(i))).calibrated())
        copy_pose(r->room.avatar(static_cast<int>(i)), r->avatars[i]);
    if (!all) {
      r->last_error.clear();
      return COMOCAP_NOT_READY;
    }
    return r->ok();
  });
}

COMOCAP_API comocap_result comocap_retarget_get_joint_positions(comocap_retarget r_h, uint32_t user_id,
                                                                uint32_t capacity, uint32_t* out_count,
                                                                double* out) {
  RetargetObject* r = resolve<RetargetObject>(r_h);
  if (r == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(r, [&] {
    if (out_count == nullptr) return r->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_count is NULL");
    auto user = std::find_if(r->users.begin(), r->users.end(), [&](const auto& u) { return u.user_id == user_id; });
    if (user == r->users.end()) return r->fail(COMOCAP_ERROR_UNKNOWN_ID, "user " + std::to_string(user_id) + " is not bound");
    const retarget::PersonSolver& p = r->room.person(user->person);
    if (!p.calibrated()) return r->fail(COMOCAP_ERROR_NOT_CALIBRATED, "user " + std::to_string(user_id) + " is still calibrating");
    *out_count = COMOCAP_BONE_COUNT;
    if (capacity == 0) return r->ok();
    if (capacity < COMOCAP_BONE_COUNT) {
      return r->fail(COMOCAP_ERROR_SIZE_INSUFFICIENT,
                     "capacity " + std::to_string(capacity) + " < " + std::to_string(COMOCAP_BONE_COUNT) + " joints");
    }
    if (out == nullptr) return r->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_positions is NULL");
    for (int b = 0; b < COMOCAP_BONE_COUNT; ++b) {
      int j = retarget::joint_for_bone(static_cast<avatar::HumanBone>(b));
      if (j < 0) j = retarget::kChest;
      for (int k = 0; k < 3; ++k) out[3 * b + k] = p.world().position[j][k];
    }
    return r->ok();
  });
}

}  // extern "C"
