// The methods (comocap, ms-comocap, env-only, joint) as policies: which measurements a method
// uses, which users are the target and in what order, and, for ms-comocap, which ranges are kept
// (section 3.3) and which users may be a target's references. The covariance structures
// (aggregate_filter.*, decoupled_filter.*) ask these questions and never test a method by name.
//
// Adding a method: a value in `Method` (and its row in kMethods, method_policy.cpp, which is the
// one place in the filter that describes a method: its name and its traits below). A method whose
// behaviour none of the traits describes adds a trait here and the structures' use of it.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/types.hpp"

namespace comocap::filter {

struct FilterState;

enum class Method { Comocap = 0, MsComocap = 1, EnvOnly = 2, Joint = 3 };
// Covariance structure of comocap, ms-comocap and env-only (joint keeps everything): see
// comocap_structure in comocap.h and docs/filter.md.
enum class Structure { Decoupled = 0, Aggregate = 1 };

const char* method_name(Method m);
bool method_from_name(const std::string& name, Method* out);

// ms-comocap ranks candidates by H P H^T / R. Scores that differ only by rounding (every candidate
// of a kind at the first step, with an isotropic covariance; builds that contract to FMA or
// vectorise differently) would otherwise be ordered by the rounding: the score is kept to 2^-24
// relative (about 6e-8, far above rounding, far below any difference that means something), and
// equal keys are ordered by queue position. Negative scores (no valid row) are kept as they are.
inline constexpr int kSelectionKeyBits = 24;
inline double selection_key(double score) {
  if (!(score > 0.0)) return score;
  int e = 0;
  const double m = std::frexp(score, &e);  // score = m 2^e, m in [0.5, 1)
  return std::ldexp(std::round(std::ldexp(m, kSelectionKeyBits)), e - kSelectionKeyBits);
}

// A range side ranked by ms-comocap in the decoupled structure.
struct SelectionCandidate {
  int kind;  // 0 environment, 1 intra-user, 2 inter-user
  double score;
  uint32_t index;  // into the queue's ranges
  int side;
};

// A method's traits (kMethods in method_policy.cpp holds one row per method).
struct MethodPolicy {
  Method method = Method::Comocap;
  const char* name = "";
  // Always the dense aggregate structure with every covariance block kept (the structure setting
  // does not apply): joint, the exact EKF over all users.
  bool dense = false;
  // Environment ranges and position fixes only; transceivers are not tied to each other, so no
  // user is a rigid group (observability monitor, held modes): env-only.
  bool environment_only = false;
  // Per step each user is the target in turn (eqs 3-5); in the aggregate structure the
  // reference-reference covariance blocks are dropped: comocap, ms-comocap.
  bool targets_in_turn = false;
  // Measurement selection (section 3.3) by H P H^T / R, and in the decoupled structure each
  // target's references limited to its nearest max_reference_users users: ms-comocap.
  bool selects = false;

  static const MethodPolicy& of(Method m);
  bool decoupled(Structure s) const { return !dense && s == Structure::Decoupled; }
  bool rigid_users() const { return !environment_only; }
  // Whether the method uses a range with (environment_link) or without an environment end.
  bool uses_range(bool environment_link) const { return environment_link || !environment_only; }
  // The k-th target of step `step`: users take turns, starting with (step mod users) and going up.
  static int target(uint64_t step, int k, int users) {
    return static_cast<int>((step + static_cast<uint64_t>(k)) % static_cast<uint64_t>(users));
  }
  // Section 3.3: how many of n candidates are kept (at least one).
  static size_t kept(double fraction, size_t n) {
    size_t keep = static_cast<size_t>(std::ceil(fraction * static_cast<double>(n)));
    return std::min(std::max<size_t>(keep, 1), n);
  }
  // Section 3.3, aggregate structure: of one target's candidates (score, queue index), the
  // kept(fraction, n) whose predicted uncertainty is largest against their noise (the diagonal of
  // H P H^T over R; ties: the earlier first) are moved to the front in queue order, so that the
  // results do not depend on the partition's order. Returns how many are kept. No allocation.
  static size_t select_top(std::vector<std::pair<double, uint32_t>>* scores, double fraction);
  // Section 3.3, decoupled structure: one user's candidates [begin, end) are grouped by kind
  // (environment, intra-user, inter-user: start[k] from begin, size[k] of them), and each
  // kind's top keep[k] = kept(fraction, size[k]) come first in its group. Ranking within a kind
  // keeps the balance between the anchoring ranges and the body ones: ranked all together, the
  // ranges between two uncertain ends always win and the anchors that fix the room frame are the
  // ones dropped. The top is found by a selection, not a sort: the order (score's
  // selection_key, then queue position, then side) is total, so the kept set is the one a sort
  // would keep, on any build. No allocation.
  static void select_by_kind(SelectionCandidate* begin, SelectionCandidate* end, double fraction,
                             size_t start[3], size_t size[3], size_t keep[3]);
};

// ms-comocap, decoupled: each target keeps the ranges to its nearest max_reference_users users (by
// the distance between the users' estimated centres). Close people are where inter-user ranges
// matter (contact, occlusion); far ones are tied to the room by the anchors anyway. This bounds
// the per-user work of a step, so the cost of a room grows with its users, not their square.
class ReferenceUsers {
 public:
  // k = max_reference_users (0: all); selects: the method limits references at all. Allocates.
  void reset(size_t users, size_t k, bool selects);
  void choose(const FilterState& state);  // once per step, before allowed(); no allocation
  bool allowed(size_t user, size_t ref) const;

 private:
  size_t users_ = 0, k_ = 0;
  // Each user's nearest k users, ascending ([users x k]), unless every user may be a reference.
  std::vector<int> allowed_;
  bool all_ = true;
  std::vector<std::pair<double, int>> distance_;  // scratch
  std::vector<Vec3> centre_;                      // scratch
};

}  // namespace comocap::filter
