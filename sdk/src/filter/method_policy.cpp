#include "filter/method_policy.hpp"

#include <algorithm>

#include "filter/filter_state.hpp"

namespace comocap::filter {

namespace {
// One row per method: the one place in the filter that says what a method does.
//                              method              name          dense  env    turns  selects
constexpr MethodPolicy kMethods[] = {
    {Method::Comocap, "comocap", false, false, true, false},
    {Method::MsComocap, "ms-comocap", false, false, true, true},
    {Method::EnvOnly, "env-only", false, true, false, false},
    {Method::Joint, "joint", true, false, false, false},
};
}  // namespace

const MethodPolicy& MethodPolicy::of(Method m) {
  for (const MethodPolicy& p : kMethods) {
    if (p.method == m) return p;
  }
  return kMethods[0];  // not reached: TrackerConfig::validate refuses unknown methods
}

const char* method_name(Method m) {
  for (const MethodPolicy& p : kMethods) {
    if (p.method == m) return p.name;
  }
  return "unknown";
}

bool method_from_name(const std::string& name, Method* out) {
  for (const MethodPolicy& p : kMethods) {
    if (name == p.name) {
      *out = p.method;
      return true;
    }
  }
  return false;
}

size_t MethodPolicy::select_top(std::vector<std::pair<double, uint32_t>>* scores, double fraction) {
  std::vector<std::pair<double, uint32_t>>& s = *scores;
  const size_t keep = kept(fraction, s.size());
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(keep - 1), s.end(),
                   [](const auto& l, const auto& r) { return l.first > r.first || (l.first == r.first && l.second < r.second); });
  std::sort(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(keep),
            [](const auto& l, const auto& r) { return l.second < r.second; });
  return keep;
}

void MethodPolicy::select_by_kind(SelectionCandidate* begin, SelectionCandidate* end, double fraction,
                                  size_t start[3], size_t size[3], size_t keep[3]) {
  auto better = [](const SelectionCandidate& l, const SelectionCandidate& r) {
    if (l.score != r.score) return l.score > r.score;
    if (l.index != r.index) return l.index < r.index;
    return l.side < r.side;
  };
  SelectionCandidate* const first = begin;
  for (int kind = 0; kind < 3; ++kind) {
    SelectionCandidate* const group_end =
        std::partition(begin, end, [kind](const SelectionCandidate& c) { return c.kind == kind; });
    const size_t n = static_cast<size_t>(group_end - begin);
    start[kind] = static_cast<size_t>(begin - first);
    size[kind] = n;
    keep[kind] = 0;
    if (n > 0) {
      keep[kind] = kept(fraction, n);
      if (keep[kind] < n) std::nth_element(begin, begin + static_cast<std::ptrdiff_t>(keep[kind] - 1), group_end, better);
    }
    begin = group_end;
  }
}

void ReferenceUsers::reset(size_t users, size_t k, bool selects) {
  users_ = users;
  k_ = k;
  all_ = true;
  if (selects && k > 0 && users > k + 1) allowed_.assign(users * k, 0);
  distance_.reserve(users);
  centre_.assign(users, Vec3::Zero());
}

void ReferenceUsers::choose(const FilterState& state) {
  const size_t users = users_;
  const size_t k = k_;
  all_ = k == 0 || users <= k + 1;
  if (all_) return;
  state.user_centroids(&centre_);
  for (size_t u = 0; u < users; ++u) {
    distance_.clear();
    for (size_t v = 0; v < users; ++v) {
      if (v != u) distance_.emplace_back((centre_[u] - centre_[v]).squaredNorm(), static_cast<int>(v));
    }
    std::nth_element(distance_.begin(), distance_.begin() + static_cast<std::ptrdiff_t>(k - 1), distance_.end());
    int* allowed = allowed_.data() + u * k;
    for (size_t j = 0; j < k; ++j) allowed[j] = distance_[j].second;
    std::sort(allowed, allowed + k);
  }
}

bool ReferenceUsers::allowed(size_t user, size_t ref) const {
  if (all_) return true;
  const int* allowed = allowed_.data() + user * k_;
  return std::binary_search(allowed, allowed + k_, static_cast<int>(ref));
}

}  // namespace comocap::filter
