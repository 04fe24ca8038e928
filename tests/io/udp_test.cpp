// Loopback only: every socket here binds or sends to 127.0.0.1 or ::1.
#include "io/udp.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <random>
#include <thread>

#include "filter/tracker_sink.hpp"
#include "io/crc32.hpp"
#include "io/source.hpp"
#include "io_helpers.hpp"

namespace comocap::io {
namespace {

// Waits until the receiver has taken `n` datagrams off the socket (the sender paces itself on
// this so the kernel's socket buffer never overflows: loss there is not what these tests test).
bool wait_for_datagrams(const Ingest& in, uint64_t n) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (in.totals().datagrams < n) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return true;
}

struct Loopback {
  std::unique_ptr<Source> source;
  std::unique_ptr<UdpSender> sender;
  uint64_t sent = 0;
  bool send(const std::vector<unsigned char>& d) {
    ++sent;
    return sender->send(d.data(), d.size());
  }
};

Loopback open_loopback(const std::string& host, const SyntheticSession& s, double window) {
  Loopback lb;
  SourceConfig sc;
  sc.ingest.senders = s.body_ids();
  sc.ingest.reorder_window = window;
  const std::string url = host.find(':') != std::string::npos ? "udp://[" + host + "]:0" : "udp://" + host + ":0";
  const Status st = Source::create(url, sc, &lb.source);
  EXPECT_TRUE(st.is_ok()) << st.message();
  if (!lb.source) return lb;
  EXPECT_NE(lb.source->local_port(), 0);
  const Status ss = UdpSender::create({host, lb.source->local_port()}, &lb.sender);
  EXPECT_TRUE(ss.is_ok()) << ss.message();
  return lb;
}

TEST(Udp, UrlsAreParsedAndBadOnesRefused) {
  Endpoint e;
  ASSERT_TRUE(parse_udp_url("udp://127.0.0.1:5005", &e).is_ok());
  EXPECT_EQ(e.host, "127.0.0.1");
  EXPECT_EQ(e.port, 5005);
  ASSERT_TRUE(parse_udp_url("udp://[::1]:6000", &e).is_ok());
  EXPECT_EQ(e.host, "::1");
  EXPECT_EQ(e.port, 6000);
  for (const char* bad : {"udp://", "udp://127.0.0.1", "udp://:5", "udp://host:99999", "udp://h:x",
                          "tcp://127.0.0.1:5", "udp://::1:5", "udp://[::1]5"}) {
    EXPECT_EQ(parse_udp_url(bad, &e).code(), COMOCAP_ERROR_ADDRESS) << bad;
  }
  std::unique_ptr<Source> src;
  EXPECT_EQ(Source::create("bogus://x", SourceConfig(), &src).code(), COMOCAP_ERROR_ADDRESS);
  EXPECT_EQ(Source::create("udp://256.1.1.1:0", SourceConfig(), &src).code(), COMOCAP_ERROR_ADDRESS);
}

TEST(Udp, MalformedDatagramsOverLoopbackAreCountedNothingApplied) {
  SyntheticSession s({});
  Loopback lb = open_loopback("127.0.0.1", s, 0.0);
  ASSERT_TRUE(lb.source && lb.sender);
  std::vector<unsigned char> good;
  const RangeMeasurement m{0.1, 100, 1000, 2.0, 0.002, 0};
  encode_ranges(100, 1, &m, 1, &good);
  std::vector<std::vector<unsigned char>> bad = {
      {good.begin(), good.begin() + 20}, std::vector<unsigned char>(kMaxDatagramBytes, 'C'), good, good, good,
      {1, 2, 3, 4, 5, 6, 7, 8, 9}};
  bad[2][0] = 'Z';   // magic
  bad[3][4] = 7;     // version
  bad[4][40] ^= 1;   // CRC
  for (const auto& b : bad) ASSERT_TRUE(lb.send(b));
  ASSERT_TRUE(wait_for_datagrams(lb.source->ingest(), lb.sent));
  auto tracker = testing::make_tracker(s.rig());
  filter::TrackerSink sink(tracker.get());
  size_t applied = 1;
  lb.source->drain(&sink, 0, &applied);
  lb.source->finish(&sink);
  EXPECT_EQ(applied, 0u);
  const IngestTotals t = lb.source->ingest().totals();
  EXPECT_EQ(t.all.malformed, bad.size());
  EXPECT_EQ(t.all.applied, 0u);
  EXPECT_EQ(tracker->pending(), 0u);
}

// 10,000 garbage datagrams interleaved with a real session: every real record is applied.
void garbage_burst(const std::string& host) {
  SyntheticSession s({});
  const auto real = testing::session_datagrams(s, 120);
  Loopback lb = open_loopback(host, s, 0.0);
  ASSERT_TRUE(lb.source && lb.sender);
  auto tracker = testing::make_tracker(s.rig());
  filter::TrackerSink sink(tracker.get());
  std::mt19937_64 rng(99);
  const size_t garbage = 10000;
  size_t garbage_sent = 0, real_sent = 0;
  std::vector<unsigned char> junk;
  while (garbage_sent < garbage || real_sent < real.size()) {
    const bool send_real = real_sent < real.size() && (garbage_sent >= garbage || rng() % 15 == 0);
    if (send_real) {
      ASSERT_TRUE(lb.send(real[real_sent++].bytes));
    } else {
      // Random bytes, or a real datagram damaged: bit flip, cut short, wrong version.
      const auto& base = real[rng() % real.size()].bytes;
      switch (rng() % 4) {
        case 0:
          junk.resize(rng() % 1500);
          for (auto& b : junk) b = static_cast<unsigned char>(rng());
          break;
        case 1:
          junk = base;
          junk[rng() % junk.size()] ^= static_cast<unsigned char>(1u << (rng() % 8));
          break;
        case 2:
          junk.assign(base.begin(), base.begin() + static_cast<long>(rng() % base.size()));
          break;
        default:
          junk = base;
          junk[4] = 2;
          break;
      }
      ASSERT_TRUE(lb.send(junk));
      ++garbage_sent;
    }
    if (lb.sent % 256 == 0) {
      ASSERT_TRUE(wait_for_datagrams(lb.source->ingest(), lb.sent));
      lb.source->drain(&sink, 0, nullptr);
    }
  }
  ASSERT_TRUE(wait_for_datagrams(lb.source->ingest(), lb.sent));
  lb.source->drain(&sink, 0, nullptr);
  lb.source->finish(&sink);
  const IngestTotals t = lb.source->ingest().totals();
  EXPECT_EQ(t.datagrams, garbage + real.size());
  EXPECT_EQ(t.all.malformed, garbage);
  EXPECT_EQ(t.all.applied, testing::record_count(real));
  EXPECT_EQ(t.all.late + t.all.duplicate + t.all.invalid + t.all.queue_overflows, 0u);
}

TEST(Udp, GarbageBurstOnIpv4LoopbackLosesNoRealRecord) { garbage_burst("127.0.0.1"); }
TEST(Udp, GarbageBurstOnIpv6LoopbackLosesNoRealRecord) { garbage_burst("::1"); }

// Reordering, duplication and resends within the window: the clean stream's estimates exactly.
// Datagrams really lost: the estimates of the clean stream without them.
TEST(Udp, LossReorderAndDuplicationGiveTheCleanStreamsEstimates) {
  SyntheticSession s({});
  const auto clean = testing::session_datagrams(s, 90);
  const double window = 0.05;
  auto run = [&](const std::vector<const testing::Datagram*>& order) {
    Loopback lb = open_loopback("127.0.0.1", s, window);
    EXPECT_TRUE(lb.source && lb.sender);
    auto tracker = testing::make_tracker(s.rig());
    filter::TrackerSink sink(tracker.get());
    for (const auto* d : order) {
      EXPECT_TRUE(lb.send(d->bytes));
      if (lb.sent % 64 == 0) {
        EXPECT_TRUE(wait_for_datagrams(lb.source->ingest(), lb.sent));
        lb.source->drain(&sink, 0, nullptr);
      }
    }
    EXPECT_TRUE(wait_for_datagrams(lb.source->ingest(), lb.sent));
    lb.source->drain(&sink, 0, nullptr);
    lb.source->finish(&sink);
    EXPECT_EQ(lb.source->ingest().totals().all.late, 0u);
    return std::make_pair(std::move(tracker), lb.source->ingest().totals());
  };
  std::vector<const testing::Datagram*> in_order;
  for (const auto& d : clean) in_order.push_back(&d);
  auto reference = run(in_order);
  EXPECT_EQ(reference.second.all.applied, testing::record_count(clean));

  auto shaken = run(testing::perturb(clean, 4.0, 0.15, 0.05, 21));
  EXPECT_EQ(shaken.second.all.applied, testing::record_count(clean));
  EXPECT_GT(shaken.second.all.duplicate, 0u);
  testing::expect_identical(*reference.first, *shaken.first);

  // True loss of every 13th datagram, on top of the reordering: compare with the clean stream
  // that never had them.
  std::vector<const testing::Datagram*> kept, lossy;
  for (size_t i = 0; i < clean.size(); ++i) {
    if (i % 13 != 5) kept.push_back(&clean[i]);
  }
  for (const auto* d : testing::perturb(clean, 4.0, 0.15, 0.0, 22)) {
    if ((d - clean.data()) % 13 != 5) lossy.push_back(d);
  }
  auto without = run(kept);
  auto lost = run(lossy);
  EXPECT_EQ(lost.second.all.applied, without.second.all.applied);
  testing::expect_identical(*without.first, *lost.first);
}

}  // namespace
}  // namespace comocap::io
