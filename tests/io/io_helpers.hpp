// Shared by the io tests: sinks that record what they are given, and the datagrams of a synthetic
// session.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <vector>

#include "filter/tracker.hpp"
#include "io/ingest.hpp"
#include "io/wire.hpp"
#include "lab/synthetic.hpp"

namespace comocap::io::testing {

// Keeps every applied record and every advance call, in order.
class CollectingSink final : public RecordSink {
 public:
  comocap_result apply(const RangeMeasurement& m) override {
    applied.push_back(m);
    return COMOCAP_SUCCESS;
  }
  comocap_result advance(double t) override {
    advances.push_back(t);
    return COMOCAP_SUCCESS;
  }
  std::vector<RangeMeasurement> applied;
  std::vector<double> advances;
};

struct Datagram {
  uint32_t sender = 0;
  uint32_t sequence = 0;
  int frame = 0;
  std::vector<unsigned char> bytes;
  size_t records = 0;
};

// One datagram per body transceiver per frame, sequence = frame.
inline std::vector<Datagram> session_datagrams(const SyntheticSession& s, int frames) {
  std::vector<Datagram> out;
  std::vector<RangeMeasurement> ranges;
  for (int f = 1; f <= frames; ++f) {
    for (size_t i = 0; i < s.body_ids().size(); ++i) {
      ranges.clear();
      s.sender_ranges(f, i, &ranges);
      Datagram d;
      d.sender = s.body_ids()[i];
      d.sequence = static_cast<uint32_t>(f);
      d.frame = f;
      d.records = ranges.size();
      encode_ranges(d.sender, d.sequence, ranges.data(), ranges.size(), &d.bytes);
      out.push_back(std::move(d));
    }
  }
  return out;
}

inline size_t record_count(const std::vector<Datagram>& ds) {
  size_t n = 0;
  for (const auto& d : ds) n += d.records;
  return n;
}

// The clean stream reordered (each datagram displaced by up to max_frames frames), with a share
// of datagrams duplicated and a share "lost" and resent max_frames later.
inline std::vector<const Datagram*> perturb(const std::vector<Datagram>& clean, double max_frames,
                                            double duplicate_share, double resend_share, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<std::pair<double, const Datagram*>> keyed;
  for (const auto& d : clean) {
    if (u01(rng) < resend_share) {
      keyed.push_back({d.frame + max_frames, &d});  // the first copy was lost
      continue;
    }
    keyed.push_back({d.frame + max_frames * u01(rng), &d});
    if (u01(rng) < duplicate_share) keyed.push_back({d.frame + max_frames * u01(rng), &d});
  }
  std::stable_sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<const Datagram*> out;
  for (const auto& k : keyed) out.push_back(k.second);
  return out;
}

inline std::unique_ptr<filter::Tracker> make_tracker(const Rig& rig) {
  std::unique_ptr<filter::Tracker> t;
  const Status s = filter::Tracker::create(rig, filter::TrackerConfig(), &t);
  EXPECT_TRUE(s.is_ok()) << s.message();
  return t;
}

inline std::vector<uint32_t> sender_ids(const SyntheticSession& s) { return s.body_ids(); }

// Bit-for-bit equality of two trackers' estimates: replay must reproduce them exactly, so this
// compares with ==, not with a tolerance.
inline void expect_identical(const filter::Tracker& a, const filter::Tracker& b) {
  ASSERT_EQ(a.state().size(), b.state().size());
  EXPECT_EQ(a.time(), b.time());
  for (Eigen::Index i = 0; i < a.state().size(); ++i) ASSERT_EQ(a.state()(i), b.state()(i)) << "state " << i;
  for (Eigen::Index i = 0; i < a.covariance().size(); ++i) {
    ASSERT_EQ(a.covariance().data()[i], b.covariance().data()[i]) << "covariance " << i;
  }
}

}  // namespace comocap::io::testing
