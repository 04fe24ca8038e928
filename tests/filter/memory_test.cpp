// The tracker's memory is linear in its users, and what it cannot hold is refused at creation:
// a tracker for 1,000 users x 13 body transceivers (decoupled comocap and ms-comocap) is created
// and run within a per-user bound; the dense covariances (joint, aggregate) and rigs beyond the
// byte budget are refused at once, naming the limit.
//
// Each creation runs in a child process under an address-space limit (so that an implementation
// that tried to allocate tens of gigabytes fails there, not on the machine), and its peak
// resident memory is read from the kernel (VmHWM, reset first through /proc/self/clear_refs).
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>

#include "core/limits.hpp"
#include "filter/tracker.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define COMOCAP_TEST_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define COMOCAP_TEST_UNDER_ASAN 1
#endif
#endif
#ifndef COMOCAP_TEST_UNDER_ASAN
#define COMOCAP_TEST_UNDER_ASAN 0
#endif

namespace comocap::filter {
namespace {

// users x per_user body transceivers and `anchors` room transceivers, ids unique for any size.
Rig big_rig(int users, int per_user, int anchors) {
  Rig rig;
  for (int u = 0; u < users; ++u) {
    EXPECT_TRUE(rig.add_user({static_cast<uint32_t>(u + 1), ""}));
    for (int k = 0; k < per_user; ++k) {
      TransceiverDesc t;
      t.id = static_cast<uint32_t>(1000000 + u * 1000 + k);
      t.user = static_cast<uint32_t>(u + 1);
      EXPECT_TRUE(rig.add_transceiver(t));
    }
  }
  for (int e = 0; e < anchors; ++e) {
    TransceiverDesc t;
    t.id = static_cast<uint32_t>(10 + e);
    t.position = Vec3(e % 2 ? 20.0 : -20.0, e % 3 ? 2.5 : 0.2, e % 4 < 2 ? -20.0 : 20.0);
    EXPECT_TRUE(rig.add_transceiver(t));
  }
  return rig;
}

long status_kb(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const size_t n = std::strlen(field);
  while (std::getline(in, line)) {
    if (line.compare(0, n, field) == 0) return std::atol(line.c_str() + n + 1);
  }
  return -1;
}

struct ChildResult {
  int code = 1;             // 0: the body returned true
  double seconds = 0.0;     // the body's wall time
  long peak_kb = -1;        // VmHWM during the body, minus the resident memory before it
  char message[512] = {};
};

// Runs body in a child process limited to `limit_bytes` more address space than it starts with.
ChildResult in_child(size_t limit_bytes, const std::function<bool(std::string*)>& body) {
  int fd[2];
  EXPECT_EQ(pipe(fd), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    close(fd[0]);
    ChildResult r;
    rlimit lim{};
    const size_t vm = static_cast<size_t>(status_kb("VmSize:")) * 1024;
    lim.rlim_cur = lim.rlim_max = vm + limit_bytes;
    setrlimit(RLIMIT_AS, &lim);
    {
      std::ofstream clear("/proc/self/clear_refs");
      clear << "5";  // resets VmHWM to the current resident size
    }
    const long rss0 = status_kb("VmRSS:");
    std::string message;
    const auto start = std::chrono::steady_clock::now();
    bool ok = false;
    try {
      ok = body(&message);
    } catch (const std::bad_alloc&) {
      message = "std::bad_alloc";
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    r.peak_kb = status_kb("VmHWM:") - rss0;
    r.code = ok ? 0 : 1;
    std::snprintf(r.message, sizeof r.message, "%s", message.c_str());
    (void)!write(fd[1], &r, sizeof r);
    _exit(0);
  }
  close(fd[1]);
  ChildResult r;
  const ssize_t got = read(fd[0], &r, sizeof r);
  close(fd[0]);
  int wstatus = 0;
  waitpid(pid, &wstatus, 0);
  if (got != static_cast<ssize_t>(sizeof r)) {
    r.code = 2;
    std::snprintf(r.message, sizeof r.message, "the child died (wait status %d)", wstatus);
  }
  return r;
}

// The linear model the tracker must keep to: bytes per user (13 body transceivers: two 78 x 78
// covariance-sized matrices of its own, initialisation bookkeeping, the monitor) and a constant
// (the measurement queues of max_pending, workspaces).
constexpr double kBytesPerUser = 256.0 * 1024;
constexpr double kFixedBytes = 96.0 * 1024 * 1024;
constexpr size_t kChildLimit = size_t(3) << 30;  // address space a child may add

// Creates the tracker, pushes a frame of ranges (every body to four anchors, and each user's
// first transceiver to its neighbour's), advances twice and reads every estimate back.
bool create_and_run(const Rig& rig, const TrackerConfig& c, std::string* message) {
  std::unique_ptr<Tracker> t;
  Status s = Tracker::create(rig, c, &t);
  if (!s) {
    *message = s.message();
    return false;
  }
  const auto& trs = rig.transceivers();
  std::vector<uint32_t> anchors, bodies;
  for (const auto& d : trs) (d.is_environment() ? anchors : bodies).push_back(d.id);
  for (size_t i = 0; i < bodies.size(); ++i) {
    const Vec3 p(0.01 * static_cast<double>(i % 1000), 1.0, 0.001 * static_cast<double>(i));
    s = t->set_initial_state(bodies[i], p, Vec3::Zero(), 0.05, 0.5);
    if (!s) {
      *message = s.message();
      return false;
    }
  }
  for (double time : {0.01, 0.02}) {
    for (size_t i = 0; i < bodies.size(); ++i) {
      TransceiverEstimate e;
      t->estimate(bodies[i], &e);
      for (size_t k = 0; k < 4 && k < anchors.size(); ++k) {  // within max_pending at 1,000 users
        const uint32_t a = anchors[(i + k) % anchors.size()];
        const Vec3& ap = trs[static_cast<size_t>(rig.transceiver_index(a))].position;
        s = t->push_range({time, bodies[i], a, (e.position - ap).norm() + 0.001, 0.002, 0});
        if (!s) break;
      }
      if (s && i + 13 < bodies.size() && i % 13 == 0) {
        TransceiverEstimate o;
        t->estimate(bodies[i + 13], &o);
        s = t->push_range({time, bodies[i], bodies[i + 13], (e.position - o.position).norm(), 0.002, 0});
      }
      if (!s) {
        *message = s.message();
        return false;
      }
    }
    s = t->advance(time);
    if (!s) {
      *message = s.message();
      return false;
    }
  }
  if (t->diagnostics().used == 0) {
    *message = "no range was used";
    return false;
  }
  for (uint32_t id : bodies) {
    TransceiverEstimate e;
    if (!t->estimate(id, &e) || !e.initialised || !e.position.allFinite()) {
      *message = "transceiver " + std::to_string(id) + " has no estimate";
      return false;
    }
  }
  return true;
}

TrackerConfig config_for(Method m, Structure s = Structure::Decoupled) {
  TrackerConfig c;
  c.method = m;
  c.structure = s;
  return c;
}

class ThousandUsers : public ::testing::TestWithParam<Method> {};

TEST_P(ThousandUsers, CreatedAndRunWithinALinearBound) {
  const Method method = GetParam();
  const TrackerConfig c = config_for(method);
#if COMOCAP_TEST_UNDER_ASAN
  // AddressSanitizer's redzones and its quarantine of freed blocks (up to 256 MB) are in the peak:
  // the bound is about the SDK's own memory, measured in the uninstrumented builds.
  GTEST_SKIP() << "memory bounds are measured without AddressSanitizer";
#endif
  long peak_kb[3] = {0, 0, 0};
  int i = 0;
  for (int users : {10, 100, 1000}) {
    const Rig rig = big_rig(users, 13, 8);
    const ChildResult r = in_child(kChildLimit, [&](std::string* m) { return create_and_run(rig, c, m); });
    ASSERT_EQ(r.code, 0) << method_name(method) << ", " << users << " users: " << r.message;
    const double bound = kFixedBytes + kBytesPerUser * users;
    EXPECT_LT(static_cast<double>(r.peak_kb) * 1024, bound)
        << method_name(method) << ", " << users << " users: peak " << r.peak_kb << " kB";
    RecordProperty("peak_kb_" + std::to_string(users), std::to_string(r.peak_kb));
    RecordProperty("seconds_" + std::to_string(users), std::to_string(r.seconds));
    std::printf("%s, %d users x 13: peak +%ld kB, %.3f s\n", method_name(method), users, r.peak_kb, r.seconds);
    peak_kb[i++] = r.peak_kb;
  }
  // Linear: the 900 users added cost at most kBytesPerUser each.
  EXPECT_LT(static_cast<double>(peak_kb[2] - peak_kb[1]) * 1024, 900 * kBytesPerUser);
}

INSTANTIATE_TEST_SUITE_P(Decoupled, ThousandUsers, ::testing::Values(Method::Comocap, Method::MsComocap),
                         [](const auto& p) { return p.param == Method::Comocap ? "comocap" : "ms_comocap"; });

TEST(TrackerMemory, DenseCovariancesAreRefusedAtOnce) {
  // 13,000 body transceivers: a 78,000 x 78,000 covariance (48.7 GB) is refused before anything
  // of that size is allocated, naming the limit; the structure keeps working below it.
  const Rig rig = big_rig(1000, 13, 8);
  struct Case {
    Method method;
    Structure structure;
    const char* names;
  };
  for (const Case& k : {Case{Method::Joint, Structure::Decoupled, "joint"},
                        Case{Method::Comocap, Structure::Aggregate, "aggregate"},
                        Case{Method::EnvOnly, Structure::Aggregate, "aggregate"}}) {
    const TrackerConfig c = config_for(k.method, k.structure);
    const ChildResult r = in_child(kChildLimit, [&](std::string* m) {
      std::unique_ptr<Tracker> t;
      const Status s = Tracker::create(rig, c, &t);
      *m = s.message();
      return s.code() == COMOCAP_ERROR_OUT_OF_MEMORY;
    });
    ASSERT_EQ(r.code, 0) << k.names << ": " << r.message;
    const std::string m = r.message;
    EXPECT_NE(m.find(k.names), std::string::npos) << m;
    EXPECT_NE(m.find("78000 x 78000"), std::string::npos) << m;
    EXPECT_NE(m.find("at most " + std::to_string(limits::kMaxDenseBodyTransceivers) + " body transceivers"),
              std::string::npos) << m;
    EXPECT_LT(r.peak_kb, 64 * 1024) << k.names << " allocated before refusing";
  }
  // Below the limit the dense structure is created.
  const Rig small = big_rig(1, 256, 4);
  std::unique_ptr<Tracker> t;
  EXPECT_TRUE(Tracker::create(small, config_for(Method::Joint, Structure::Aggregate), &t));
}

TEST(TrackerMemory, BeyondTheByteBudgetIsRefusedAtOnce) {
  // 200 users x 256 transceivers: each user's filter is 1536 x 1536 (two such matrices, 38 MB),
  // 7.5 GB in all: over the tracker's budget, refused before allocating.
  const Rig rig = big_rig(200, static_cast<int>(limits::kMaxTransceiversPerUser), 4);
  const ChildResult r = in_child(kChildLimit, [&](std::string* m) {
    std::unique_ptr<Tracker> t;
    const Status s = Tracker::create(rig, config_for(Method::Comocap), &t);
    *m = s.message();
    return s.code() == COMOCAP_ERROR_OUT_OF_MEMORY;
  });
  ASSERT_EQ(r.code, 0) << r.message;
  const std::string m = r.message;
  EXPECT_NE(m.find("at most " + std::to_string(limits::kMaxTrackerBytes >> 20) + " MiB"), std::string::npos) << m;
  EXPECT_LT(r.peak_kb, 64 * 1024) << "allocated before refusing";
  // A queue capacity whose buffers alone exceed the budget, likewise.
  TrackerConfig c = config_for(Method::Comocap);
  c.max_pending = 4000000000u;
  std::unique_ptr<Tracker> t;
  const Status s = Tracker::create(big_rig(2, 3, 4), c, &t);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_OUT_OF_MEMORY) << s.message();
  EXPECT_NE(s.message().find("MiB"), std::string::npos) << s.message();
}


TEST(TrackerMemory, ReferenceBatchesGiveIdenticalResults) {
  // Past its reference workspaces a user's references are marginalised in batches, their ranges
  // linearised again: bitwise the same as with a workspace for every reference, for comocap and
  // for ms-comocap taking every user, on one thread and on three.
  const Rig rig = big_rig(7, 3, 4);
  std::vector<uint32_t> bodies, anchors;
  std::vector<Vec3> anchor_pos;
  for (const auto& d : rig.transceivers()) {
    if (d.is_environment()) {
      anchors.push_back(d.id);
      anchor_pos.push_back(d.position);
    } else {
      bodies.push_back(d.id);
    }
  }
  auto truth = [](size_t i, double t) {
    return Vec3(0.5 * static_cast<double>(i % 7) + 0.1 * t, 0.3 + 0.2 * static_cast<double>(i % 3), 0.4 * std::sin(static_cast<double>(i) + t));
  };
  for (Method method : {Method::Comocap, Method::MsComocap}) {
    for (bool spread : {false, true}) {
      std::unique_ptr<Tracker> t[3];
      for (int k = 0; k < 3; ++k) {
        TrackerConfig c = config_for(method);
        c.max_reference_users = 0;
        c.gate_chi2 = 0.0;
        c.group_window = spread ? 0.01 : 0.0;
        c.reference_workspaces = k == 0 ? 0 : (k == 1 ? 1 : 2);
        c.threads = k == 2 ? 3 : 0;
        ASSERT_TRUE(Tracker::create(rig, c, &t[k]));
        for (size_t i = 0; i < bodies.size(); ++i) {
          ASSERT_TRUE(t[k]->set_initial_state(bodies[i], truth(i, 0.0) + Vec3(0.01, -0.01, 0.0), Vec3::Zero(), 0.05, 0.2));
        }
      }
      for (int f = 1; f <= 20; ++f) {
        const double time = 0.01 * f;
        for (size_t i = 0; i < bodies.size(); ++i) {
          const double ti = spread ? time - 1e-4 * static_cast<double>(i % 50) : time;
          for (size_t e = 0; e < anchors.size(); ++e) {
            const RangeMeasurement m{ti, bodies[i], anchors[e], (truth(i, time) - anchor_pos[e]).norm(), 0.002, 0};
            for (auto& tr : t) ASSERT_TRUE(tr->push_range(m));
          }
          for (size_t j = i + 1; j < bodies.size(); ++j) {
            const RangeMeasurement m{ti, bodies[i], bodies[j], (truth(i, time) - truth(j, time)).norm(), 0.002, 0};
            for (auto& tr : t) ASSERT_TRUE(tr->push_range(m));
          }
        }
        for (auto& tr : t) ASSERT_TRUE(tr->advance(time));
      }
      for (int k = 1; k < 3; ++k) {
        EXPECT_EQ(t[0]->state(), t[k]->state()) << method_name(method) << " workspaces " << k;
        EXPECT_EQ(t[0]->covariance(), t[k]->covariance()) << method_name(method) << " workspaces " << k;
        EXPECT_EQ(t[0]->diagnostics().nis_sum, t[k]->diagnostics().nis_sum);
      }
      EXPECT_GT(t[0]->diagnostics().total_used, 0u);
    }
  }
}

TEST(TrackerMemory, InitialisationPastItsRangesKeepsTheLowestNodes) {
  // A transceiver that hears more known transceivers than the initialisation keeps
  // (limits::kInitialisationRanges) is initialised from the lowest rig indices, as
  // multilateration takes them. The ranges to the others are 1 m wrong here: kept instead of the
  // lowest, they would spoil the start; in the update they are gated. So hearing them all gives
  // exactly the estimate of hearing only the lowest.
  const int keep = static_cast<int>(limits::kInitialisationRanges);
  const int anchors = keep + 36;
  Rig rig;
  ASSERT_TRUE(rig.add_user({1, ""}));
  TransceiverDesc body;
  body.id = 1;
  body.user = 1;
  ASSERT_TRUE(rig.add_transceiver(body));
  std::vector<Vec3> pos;
  for (int e = 0; e < anchors; ++e) {
    TransceiverDesc t;
    t.id = static_cast<uint32_t>(100 + e);
    t.position = Vec3(3.0 * std::cos(0.7 * e), 0.2 + 0.05 * e, 3.0 * std::sin(0.7 * e));
    pos.push_back(t.position);
    ASSERT_TRUE(rig.add_transceiver(t));
  }
  const Vec3 p(0.3, 1.1, -0.2);
  std::unique_ptr<Tracker> all, lowest;
  ASSERT_TRUE(Tracker::create(rig, config_for(Method::Comocap), &all));
  ASSERT_TRUE(Tracker::create(rig, config_for(Method::Comocap), &lowest));
  // Highest indices first, so that the list fills with the ones to be dropped.
  for (int e = anchors - 1; e >= 0; --e) {
    const double r = (p - pos[static_cast<size_t>(e)]).norm() + 1e-3 * std::sin(3.0 * e) + (e < keep ? 0.0 : 1.0);
    ASSERT_TRUE(all->push_range({0.0, 1, static_cast<uint32_t>(100 + e), r, 0.002, 0}));
    if (e < keep) {
      ASSERT_TRUE(lowest->push_range({0.0, 1, static_cast<uint32_t>(100 + e), r, 0.002, 0}));
    }
  }
  ASSERT_TRUE(all->advance(0.0));
  ASSERT_TRUE(lowest->advance(0.0));
  EXPECT_EQ(all->diagnostics().gated, 36u);
  TransceiverEstimate a, b;
  ASSERT_TRUE(all->estimate(1, &a));
  ASSERT_TRUE(lowest->estimate(1, &b));
  ASSERT_TRUE(a.initialised);
  EXPECT_LT((a.position - p).norm(), 0.01);
  EXPECT_EQ(a.position, b.position);
  EXPECT_EQ(a.covariance, b.covariance);
}

}  // namespace
}  // namespace comocap::filter
