// The I/O C API as an engine uses it: only comocap.h and comocap_io.h, only the shared library.
// Sockets bind and send on 127.0.0.1 only.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "comocap/comocap_io.h"

namespace {

constexpr double kRate = 60.0;

struct Scene {
  comocap_rig rig = nullptr;
  std::vector<uint32_t> body = {101, 102, 201, 202};
  double anchors[4][3] = {{-3, 0.2, -3}, {3, 2.5, -3}, {3, 0.2, 3}, {-3, 2.5, 3}};
  Scene() {
    comocap_rig_create(&rig);
    for (uint32_t u : {1u, 2u}) {
      comocap_user_info ui = COMOCAP_USER_INFO_INIT;
      ui.user_id = u;
      comocap_rig_add_user(rig, &ui);
      for (uint32_t k : {1u, 2u}) {
        comocap_transceiver_info ti = COMOCAP_TRANSCEIVER_INFO_INIT;
        ti.transceiver_id = u * 100 + k;
        ti.user_id = u;
        comocap_rig_add_transceiver(rig, &ti);
      }
    }
    for (uint32_t e = 0; e < 4; ++e) {
      comocap_transceiver_info ti = COMOCAP_TRANSCEIVER_INFO_INIT;
      ti.transceiver_id = 1000 + e;
      ti.user_id = COMOCAP_ENVIRONMENT_USER;
      for (int a = 0; a < 3; ++a) ti.position[a] = anchors[e][a];
      comocap_rig_add_transceiver(rig, &ti);
    }
  }
  ~Scene() { comocap_rig_destroy(rig); }
  void truth(size_t i, double t, double p[3]) const {
    p[0] = -0.8 + 0.5 * static_cast<double>(i) + 0.2 * std::sin(t);
    p[1] = 0.5 + 0.3 * static_cast<double>(i % 2);
    p[2] = 0.3 * std::cos(0.7 * t + static_cast<double>(i));
  }
  // The ranges body transceiver i reports at frame f (to every anchor), with a fixed error
  // pattern so every run sees the same numbers.
  std::vector<comocap_range_measurement> frame(int f, size_t i) const {
    std::vector<comocap_range_measurement> out;
    const double t = f / kRate;
    double p[3];
    truth(i, t, p);
    for (int e = 0; e < 4; ++e) {
      comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
      m.time = t;
      m.from_id = body[i];
      m.to_id = 1000u + static_cast<uint32_t>(e);
      double d2 = 0;
      for (int a = 0; a < 3; ++a) d2 += (p[a] - anchors[e][a]) * (p[a] - anchors[e][a]);
      m.range = std::sqrt(d2) + 0.001 * std::sin(13.0 * f + 7.0 * static_cast<double>(i) + e);
      m.sigma = 0.002;
      out.push_back(m);
    }
    return out;
  }
  std::vector<unsigned char> datagram(int f, size_t i) const {
    const auto r = frame(f, i);
    std::vector<unsigned char> d(2048);
    size_t n = 0;
    EXPECT_EQ(comocap_encode_ranges(body[i], static_cast<uint32_t>(f), r.data(), static_cast<uint32_t>(r.size()),
                                    d.data(), d.size(), &n),
              COMOCAP_SUCCESS);
    d.resize(n);
    return d;
  }
};

comocap_tracker make_tracker(comocap_rig rig) {
  comocap_tracker t = nullptr;
  EXPECT_EQ(comocap_tracker_create(rig, nullptr, &t), COMOCAP_SUCCESS);
  return t;
}

std::vector<comocap_transceiver_state> states(comocap_tracker t) {
  uint32_t n = 0;
  comocap_tracker_get_states(t, 0, &n, nullptr);
  std::vector<comocap_transceiver_state> s(n);
  for (auto& e : s) e = COMOCAP_TRANSCEIVER_STATE_INIT;
  EXPECT_EQ(comocap_tracker_get_states(t, n, &n, s.data()), COMOCAP_SUCCESS);
  return s;
}

void expect_same_states(comocap_tracker a, comocap_tracker b) {
  const auto sa = states(a), sb = states(b);
  ASSERT_EQ(sa.size(), sb.size());
  for (size_t i = 0; i < sa.size(); ++i) {
    ASSERT_EQ(sa[i].initialised, sb[i].initialised);
    for (int k = 0; k < 3; ++k) ASSERT_EQ(sa[i].position[k], sb[i].position[k]);  // bit for bit
    for (int k = 0; k < 9; ++k) ASSERT_EQ(sa[i].position_covariance[k], sb[i].position_covariance[k]);
  }
}

TEST(IoApi, NullHandlesAndBadArgumentsAreRefused) {
  comocap_source_destroy(nullptr);
  comocap_recorder_destroy(nullptr);
  comocap_source s = nullptr;
  EXPECT_EQ(comocap_source_create(nullptr, nullptr, &s), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(comocap_source_create("gopher://x", nullptr, &s), COMOCAP_ERROR_ADDRESS);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("gopher://x"), std::string::npos);
  EXPECT_EQ(s, nullptr);
  comocap_source_config cfg = COMOCAP_SOURCE_CONFIG_INIT;
  cfg.type = COMOCAP_TYPE_TRACKER_CONFIG;
  EXPECT_EQ(comocap_source_create("push:", &cfg, &s), COMOCAP_ERROR_STRUCTURE_TYPE);
  cfg = COMOCAP_SOURCE_CONFIG_INIT;
  cfg.reorder_window = -1.0;
  EXPECT_EQ(comocap_source_create("push:", &cfg, &s), COMOCAP_ERROR_CONFIG_INVALID);
  EXPECT_EQ(comocap_source_create("file:///nonexistent/x.cmrec", nullptr, &s), COMOCAP_ERROR_FILE_IO);
  EXPECT_EQ(comocap_source_drain(nullptr, 0, nullptr), COMOCAP_ERROR_HANDLE_INVALID);
  ASSERT_EQ(comocap_source_create("push:", nullptr, &s), COMOCAP_SUCCESS);
  EXPECT_EQ(comocap_source_drain(s, 0, nullptr), COMOCAP_ERROR_CALL_ORDER);
  EXPECT_NE(std::string(comocap_source_last_error(s)).find("attach"), std::string::npos);
  size_t n = 0;
  comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
  m.range = NAN;
  EXPECT_EQ(comocap_encode_ranges(1, 1, &m, 1, nullptr, 0, &n), COMOCAP_ERROR_NOT_FINITE);
  m.range = 1.0;
  EXPECT_EQ(comocap_encode_ranges(1, 1, &m, 1, nullptr, 0, &n), COMOCAP_ERROR_SIZE_INSUFFICIENT);
  EXPECT_EQ(n, 68u);
  m.type = COMOCAP_TYPE_POSITION_FIX;
  EXPECT_EQ(comocap_source_push_ranges(s, 1, 1, &m, 1), COMOCAP_ERROR_STRUCTURE_TYPE);
  comocap_source_destroy(s);
}

TEST(IoApi, MalformedDatagramsReturnTheirCodeAndAreCounted) {
  Scene scene;
  comocap_source_config cfg = COMOCAP_SOURCE_CONFIG_INIT;
  cfg.senders = scene.body.data();
  cfg.sender_count = static_cast<uint32_t>(scene.body.size());
  comocap_source s = nullptr;
  ASSERT_EQ(comocap_source_create("push:", &cfg, &s), COMOCAP_SUCCESS);
  const auto good = scene.datagram(1, 0);
  auto magic = good, version = good, crc = good;
  magic[0] = 'X';
  version[4] = 3;
  crc[50] ^= 4;
  EXPECT_EQ(comocap_source_push_datagram(s, good.data(), 10), COMOCAP_ERROR_TRUNCATED);
  EXPECT_EQ(comocap_source_push_datagram(s, magic.data(), magic.size()), COMOCAP_ERROR_FORMAT_MAGIC);
  EXPECT_EQ(comocap_source_push_datagram(s, version.data(), version.size()), COMOCAP_ERROR_FORMAT_VERSION);
  EXPECT_EQ(comocap_source_push_datagram(s, crc.data(), crc.size()), COMOCAP_ERROR_CHECKSUM);
  std::vector<unsigned char> big(70000, 0);
  EXPECT_EQ(comocap_source_push_datagram(s, big.data(), big.size()), COMOCAP_ERROR_PARSE);
  comocap_tracker t = make_tracker(scene.rig);
  ASSERT_EQ(comocap_source_attach(s, t), COMOCAP_SUCCESS);
  uint32_t applied = 7;
  EXPECT_EQ(comocap_source_finish(s, &applied), COMOCAP_SUCCESS);
  EXPECT_EQ(applied, 0u);
  comocap_source_totals tot = COMOCAP_SOURCE_TOTALS_INIT;
  ASSERT_EQ(comocap_source_get_totals(s, &tot), COMOCAP_SUCCESS);
  EXPECT_EQ(tot.datagrams, 5u);
  EXPECT_EQ(tot.all.malformed, 5u);
  EXPECT_EQ(tot.all.crc_failures, 1u);
  EXPECT_EQ(tot.all.applied, 0u);
  uint32_t count = 0;
  ASSERT_EQ(comocap_source_get_sender_stats(s, 0, &count, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(count, 4u);
  std::vector<comocap_sender_stats> st(count);
  for (auto& e : st) e = COMOCAP_SENDER_STATS_INIT;
  EXPECT_EQ(comocap_source_get_sender_stats(s, 1, &count, st.data()), COMOCAP_ERROR_SIZE_INSUFFICIENT);
  ASSERT_EQ(comocap_source_get_sender_stats(s, count, &count, st.data()), COMOCAP_SUCCESS);
  uint64_t crc_for_101 = 0;
  for (const auto& e : st) {
    if (e.sender == 101) crc_for_101 = e.crc_failures;
  }
  EXPECT_EQ(crc_for_101, 1u);
  comocap_source_destroy(s);
  comocap_tracker_destroy(t);
}

// Push through the API, record while tracking, replay the file: identical estimates.
TEST(IoApi, RecordThenReplayGivesIdenticalEstimates) {
  Scene scene;
  const std::string path = std::string(COMOCAP_BINARY_DIR) + "/io_api_" + std::to_string(::getpid()) + ".cmrec";
  comocap_source_config cfg = COMOCAP_SOURCE_CONFIG_INIT;
  cfg.reorder_window = 0.05;
  cfg.senders = scene.body.data();
  cfg.sender_count = static_cast<uint32_t>(scene.body.size());
  comocap_source live = nullptr;
  ASSERT_EQ(comocap_source_create("push:", &cfg, &live), COMOCAP_SUCCESS);
  comocap_tracker live_tracker = make_tracker(scene.rig);
  comocap_recorder rec = nullptr;
  comocap_recorder_config rc = COMOCAP_RECORDER_CONFIG_INIT;
  rc.max_chunk_records = 50;
  ASSERT_EQ(comocap_recorder_create(path.c_str(), scene.rig, &rc, &rec), COMOCAP_SUCCESS);
  ASSERT_EQ(comocap_source_attach(live, live_tracker), COMOCAP_SUCCESS);
  ASSERT_EQ(comocap_source_set_recorder(live, rec), COMOCAP_SUCCESS);
  for (int f = 1; f <= 60; ++f) {
    // Senders in reverse order; every third frame re-sends the previous one (duplicates).
    for (size_t i = scene.body.size(); i-- > 0;) {
      const int frame = (f % 3 == 0) ? f - 1 : f;
      const auto r = scene.frame(frame, i);
      ASSERT_EQ(comocap_source_push_ranges(live, scene.body[i], static_cast<uint32_t>(frame), r.data(),
                                           static_cast<uint32_t>(r.size())),
                COMOCAP_SUCCESS);
    }
    ASSERT_EQ(comocap_source_drain(live, 0, nullptr), COMOCAP_SUCCESS);
  }
  ASSERT_EQ(comocap_source_finish(live, nullptr), COMOCAP_SUCCESS);
  comocap_source_totals tot = COMOCAP_SOURCE_TOTALS_INIT;
  comocap_source_get_totals(live, &tot);
  const uint64_t applied = tot.all.applied;
  EXPECT_EQ(applied, 40u * 4u * 4u);
  EXPECT_EQ(tot.all.duplicate, 20u * 4u * 4u);
  EXPECT_EQ(tot.all.late, 0u);
  EXPECT_EQ(comocap_source_set_recorder(live, nullptr), COMOCAP_SUCCESS);
  comocap_recorder_destroy(rec);

  for (int run = 0; run < 2; ++run) {
    comocap_source replay = nullptr;
    ASSERT_EQ(comocap_source_create(("file://" + path).c_str(), nullptr, &replay), COMOCAP_SUCCESS)
        << comocap_thread_last_error();
    comocap_rig rig = nullptr;
    comocap_rig_create(&rig);
    ASSERT_EQ(comocap_source_get_rig(replay, rig), COMOCAP_SUCCESS);
    comocap_tracker t = make_tracker(rig);
    comocap_rig_destroy(rig);
    ASSERT_EQ(comocap_source_attach(replay, t), COMOCAP_SUCCESS);
    comocap_result r = COMOCAP_SUCCESS;
    while (r == COMOCAP_SUCCESS) r = comocap_source_drain(replay, 64, nullptr);
    EXPECT_EQ(r, COMOCAP_END_OF_STREAM);
    comocap_source_totals rt = COMOCAP_SOURCE_TOTALS_INIT;
    comocap_source_get_totals(replay, &rt);
    EXPECT_EQ(rt.all.applied, applied);
    EXPECT_EQ(rt.file_skipped_bytes, 0u);
    expect_same_states(live_tracker, t);
    comocap_source_destroy(replay);
    comocap_tracker_destroy(t);
  }
  comocap_source_destroy(live);
  comocap_tracker_destroy(live_tracker);
  std::remove(path.c_str());
}

TEST(IoApi, UdpSourceOnLoopbackFeedsTheTracker) {
  Scene scene;
  comocap_source_config cfg = COMOCAP_SOURCE_CONFIG_INIT;
  cfg.senders = scene.body.data();
  cfg.sender_count = static_cast<uint32_t>(scene.body.size());
  comocap_source s = nullptr;
  ASSERT_EQ(comocap_source_create("udp://127.0.0.1:0", &cfg, &s), COMOCAP_SUCCESS) << comocap_thread_last_error();
  uint16_t port = 0;
  ASSERT_EQ(comocap_source_get_local_port(s, &port), COMOCAP_SUCCESS);
  ASSERT_NE(port, 0);
  comocap_tracker t = make_tracker(scene.rig);
  ASSERT_EQ(comocap_source_attach(s, t), COMOCAP_SUCCESS);
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  uint64_t sent = 0;
  for (int f = 1; f <= 30; ++f) {
    for (size_t i = 0; i < scene.body.size(); ++i) {
      const auto d = scene.datagram(f, i);
      ASSERT_EQ(::sendto(fd, d.data(), d.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to),
                static_cast<ssize_t>(d.size()));
      ++sent;
    }
  }
  ::close(fd);
  comocap_source_totals tot = COMOCAP_SOURCE_TOTALS_INIT;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  do {
    comocap_bool32 ready = COMOCAP_FALSE;
    comocap_source_wait(s, 0.01, &ready);
    comocap_source_drain(s, 0, nullptr);
    comocap_source_get_totals(s, &tot);
  } while (tot.datagrams < sent && std::chrono::steady_clock::now() < until);
  comocap_source_finish(s, nullptr);
  comocap_source_get_totals(s, &tot);
  EXPECT_EQ(tot.datagrams, sent);
  EXPECT_EQ(tot.all.applied, sent * 4);
  comocap_transceiver_state st = COMOCAP_TRANSCEIVER_STATE_INIT;
  EXPECT_EQ(comocap_tracker_get_state(t, 101, &st), COMOCAP_SUCCESS);
  EXPECT_EQ(st.initialised, 1);
  double p[3];
  scene.truth(0, 30 / kRate, p);
  // Each range is off by 1 mm x sin(a phase that jumps by 13 rad a frame): RMS 0.71 mm, 0.35 x the
  // 2 mm the tracker is told, so the error is expected near 0.35 of the tracker's own sd per axis
  // (measured 0.47, 0.21, 0.36 sd: 0.7, 0.6, 0.5 mm). Within 1.5 sd per axis, four times that.
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(st.position[a], p[a], 1.5 * std::sqrt(st.position_covariance[4 * a])) << a;
  comocap_source_destroy(s);
  comocap_tracker_destroy(t);
}

}  // namespace
