#include "io/ingest.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <fstream>

#include "filter/tracker_sink.hpp"
#include "common/counting_new.hpp"
#include "io/crc32.hpp"
#include "io_helpers.hpp"

namespace comocap::io {
namespace {

using testing::CollectingSink;

std::unique_ptr<Ingest> make_ingest(std::vector<uint32_t> senders, double window = 0.0,
                                    ApplyMode mode = ApplyMode::Stepped, uint32_t queue = 4096) {
  IngestConfig c;
  c.senders = std::move(senders);
  c.reorder_window = window;
  c.mode = mode;
  c.queue_capacity = queue;
  std::unique_ptr<Ingest> in;
  const Status s = Ingest::create(c, &in);
  EXPECT_TRUE(s.is_ok()) << s.message();
  return in;
}

std::vector<unsigned char> datagram(uint32_t sender, uint32_t seq, std::vector<RangeMeasurement> r) {
  std::vector<unsigned char> d;
  encode_ranges(sender, seq, r.data(), r.size(), &d);
  return d;
}

RangeMeasurement rm(double t, uint32_t from, uint32_t to, double range = 1.0) {
  return {t, from, to, range, 0.002, 0};
}

TEST(Ingest, MalformedDatagramsAreCountedAndNothingIsApplied) {
  auto in = make_ingest({7});
  const auto good = datagram(7, 1, {rm(0.1, 100, 1000)});
  std::vector<std::vector<unsigned char>> bad;
  bad.emplace_back(good.begin(), good.begin() + 30);  // truncated
  std::vector<unsigned char> oversized(kMaxDatagramBytes + 10, 0);
  std::copy(good.begin(), good.end(), oversized.begin());
  bad.push_back(oversized);
  auto magic = good;
  magic[1] = 'X';
  bad.push_back(magic);
  auto version = good;
  version[4] = 9;
  bad.push_back(version);
  auto crc = good;
  crc[30] ^= 0x10;
  bad.push_back(crc);
  bad.push_back({0xde, 0xad, 0xbe, 0xef, 0x01});  // random bytes
  for (const auto& b : bad) EXPECT_NE(in->offer_datagram(b.data(), b.size()), DecodeError::None);
  in->offer_oversized();
  CollectingSink sink;
  EXPECT_EQ(in->flush(&sink), 0u);
  EXPECT_TRUE(sink.applied.empty());
  const IngestTotals t = in->totals();
  EXPECT_EQ(t.datagrams, bad.size() + 1);
  EXPECT_EQ(t.all.malformed, bad.size() + 1);
  EXPECT_EQ(t.all.received, 0u);
  EXPECT_EQ(t.all.applied, 0u);
  // Truncated, version and CRC ones carry a readable sender field naming sender 7.
  const auto per = in->sender_stats();
  ASSERT_EQ(per.size(), 1u);
  EXPECT_EQ(per[0].malformed, 3u);
  EXPECT_EQ(per[0].crc_failures, 1u);
  // By reason: the five kinds above, the socket's oversized report with them.
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::None)], 0u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Truncated)], 1u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Oversized)], 2u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Magic)], 2u);  // "XMCP" and the random bytes
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Version)], 1u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Checksum)], 1u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Malformed)], 0u);
}

// The process's resident set (bytes), from /proc/self/statm.
size_t resident_bytes() {
  std::ifstream in("/proc/self/statm");
  size_t size = 0, resident = 0;
  in >> size >> resident;
  return resident * static_cast<size_t>(::sysconf(_SC_PAGESIZE));
}

// A sink that only counts (no storage of its own).
class CountingSink final : public RecordSink {
 public:
  comocap_result apply(const RangeMeasurement&) override {
    ++applied;
    return COMOCAP_SUCCESS;
  }
  comocap_result advance(double) override { return COMOCAP_SUCCESS; }
  size_t applied = 0;
};

// The engine's buffers are in memory from creation: draining a full queue after a stall touches
// no new pages (no page faults on the engine thread, a footprint that does not creep while running).
TEST(Ingest, StorageIsResidentFromCreation) {
  constexpr uint32_t kQueue = 1u << 18;  // 16 MB of queued records, as a long stall may leave
  auto in = make_ingest({7}, 0.0, ApplyMode::Push, kQueue);
  std::vector<RangeMeasurement> r(400);
  std::vector<unsigned char> d;
  const size_t before = resident_bytes();
  uint32_t seq = 0;
  while (in->free_space() >= r.size()) {
    const double t = 0.01 * ++seq;
    for (auto& m : r) m = rm(t, 100, 1000);
    d.clear();
    encode_ranges(7, seq, r.data(), r.size(), &d);
    ASSERT_EQ(in->offer_datagram(d.data(), d.size()), DecodeError::None);
  }
  CountingSink sink;
  EXPECT_EQ(in->drain(&sink), static_cast<size_t>(seq) * r.size());
  const size_t after = resident_bytes();
  EXPECT_LT(after - std::min(after, before), 2u << 20) << "draining " << seq * r.size() << " records made "
                                                       << (after - before) / 1024 << " KB newly resident";
}

// Every kind of refused datagram, once the ingest exists, costs no allocation: the decoder builds
// its message only for callers that ask for one (the recording reader), never on the datagram path.
TEST(Ingest, RefusingADatagramDoesNotAllocate) {
  auto in = make_ingest({7});
  const auto good = datagram(7, 1, {rm(0.1, 100, 1000), rm(0.1, 100, 1001)});
  std::vector<std::vector<unsigned char>> bad;
  bad.emplace_back(good.begin(), good.begin() + 30);      // truncated after the header
  bad.emplace_back(good.begin(), good.begin() + 2);       // truncated before the magic ends
  bad.emplace_back(kMaxDatagramBytes + 10, 0);            // oversized
  auto magic = good;
  magic[1] = 'X';
  bad.push_back(magic);
  auto version = good;
  version[4] = 9;
  bad.push_back(version);
  auto crc = good;
  crc[30] ^= 0x10;
  bad.push_back(crc);
  auto count = good;
  count[16] = 0xff;  // record count 255 against a payload of two records
  const uint32_t c = crc32(count.data(), count.size() - 4);
  std::memcpy(count.data() + count.size() - 4, &c, 4);
  bad.push_back(count);
  auto payload = good;
  const uint32_t huge = 0x7fffffffu;  // payload length beyond any datagram
  std::memcpy(payload.data() + 20, &huge, 4);
  bad.push_back(payload);
  const long before = g_allocations.load();
  for (int round = 0; round < 100; ++round) {
    for (const auto& b : bad) in->offer_datagram(b.data(), b.size());
  }
  const long after = g_allocations.load();
  EXPECT_EQ(after - before, 0);
  const IngestTotals t = in->totals();
  EXPECT_EQ(t.all.malformed, 100u * bad.size());
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Truncated)], 200u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Oversized)], 200u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Magic)], 100u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Version)], 100u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Checksum)], 100u);
  EXPECT_EQ(t.rejected[static_cast<size_t>(DecodeError::Malformed)], 100u);
}

TEST(Ingest, DuplicatesUnknownSendersAndLateRecordsAreDroppedAndCounted) {
  auto in = make_ingest({7, 8});
  const auto a = datagram(7, 1, {rm(0.10, 100, 1000), rm(0.10, 101, 1000)});
  const auto b = datagram(8, 1, {rm(0.20, 100, 1000)});
  const auto stranger = datagram(9, 1, {rm(0.15, 100, 1000)});
  const auto old = datagram(8, 2, {rm(0.05, 100, 1000)});
  in->offer_datagram(a.data(), a.size());
  in->offer_datagram(a.data(), a.size());  // duplicate
  in->offer_datagram(b.data(), b.size());
  in->offer_datagram(stranger.data(), stranger.size());
  CollectingSink sink;
  EXPECT_EQ(in->drain(&sink), 2u);  // stepped: 0.20 stays open until a later time or flush
  in->offer_datagram(old.data(), old.size());  // older than what was released
  in->offer_datagram(b.data(), b.size());      // duplicate again, after release
  in->flush(&sink);
  ASSERT_EQ(sink.applied.size(), 3u);
  const IngestTotals t = in->totals();
  EXPECT_EQ(t.unknown_sender, 1u);
  EXPECT_EQ(t.all.duplicate, 3u);
  EXPECT_EQ(t.all.late, 1u);
  EXPECT_EQ(t.all.applied, 3u);
  EXPECT_EQ(t.all.received, 7u);
}

TEST(Ingest, SequencesFarBehindCountAsLateNotApplied) {
  auto in = make_ingest({7});
  const auto newest = datagram(7, 5000, {rm(1.0, 100, 1000)});
  const auto ancient = datagram(7, 10, {rm(2.0, 100, 1000)});
  in->offer_datagram(newest.data(), newest.size());
  in->offer_datagram(ancient.data(), ancient.size());
  CollectingSink sink;
  in->flush(&sink);
  EXPECT_EQ(sink.applied.size(), 1u);
  EXPECT_EQ(in->sender_stats()[0].late, 1u);
}

TEST(Ingest, ReorderWindowRestoresTimestampOrder) {
  auto in = make_ingest({7}, 0.05);
  const double times[] = {0.00, 0.03, 0.01, 0.02, 0.06, 0.04, 0.09, 0.05, 0.20};
  uint32_t seq = 0;
  for (double t : times) {
    const auto d = datagram(7, ++seq, {rm(t, 100, 1000)});
    in->offer_datagram(d.data(), d.size());
  }
  CollectingSink sink;
  in->drain(&sink);
  // Released: everything at or below 0.20 - 0.05.
  ASSERT_EQ(sink.applied.size(), 7u);
  for (size_t i = 1; i < sink.applied.size(); ++i) EXPECT_LE(sink.applied[i - 1].time, sink.applied[i].time);
  EXPECT_EQ(in->held(), 2u + 1u - 1u);  // 0.09 and 0.20 in the buffer (0.06 is the open step)
  in->flush(&sink);
  EXPECT_EQ(sink.applied.size(), 9u);
  // Stepped mode: one advance per distinct timestamp, in order.
  ASSERT_EQ(sink.advances.size(), 9u);
  for (size_t i = 1; i < sink.advances.size(); ++i) EXPECT_LT(sink.advances[i - 1], sink.advances[i]);
}

TEST(Ingest, FullQueueDropsTheNewestDatagramWholeAndCountsIt) {
  const uint32_t capacity = static_cast<uint32_t>(kMaxRecordsPerDatagram);
  auto in = make_ingest({7}, 0.0, ApplyMode::Push, capacity);
  std::vector<RangeMeasurement> big(capacity - 10, rm(0.1, 100, 1000));
  const auto first = datagram(7, 1, big);
  const auto second = datagram(7, 2, std::vector<RangeMeasurement>(20, rm(0.2, 100, 1000)));
  in->offer_datagram(first.data(), first.size());
  in->offer_datagram(second.data(), second.size());
  EXPECT_EQ(in->sender_stats()[0].queue_overflows, 20u);
  CollectingSink sink;
  EXPECT_EQ(in->drain(&sink), capacity - 10);
  // Not marked as seen: the same datagram sent again now gets in.
  in->offer_datagram(second.data(), second.size());
  EXPECT_EQ(in->drain(&sink), 20u);
  EXPECT_EQ(in->sender_stats()[0].duplicate, 0u);
}

// The plugin's inbox configuration: records without sequence numbers, no reordering, a queue
// smaller than a datagram. Batches are queued or refused whole, reach the sink in queue order
// (an older time after a newer one is not dropped as late: the sink judges it), and the high-water
// mark is kept.
TEST(Ingest, UnsequencedRecordsKeepQueueOrderAndAreRefusedWholeWhenFull) {
  IngestConfig c;
  c.senders = {0};
  c.mode = ApplyMode::Push;
  c.reorder = false;
  c.datagrams = false;
  c.queue_capacity = 4;
  c.reorder_capacity = 1;
  std::unique_ptr<Ingest> in;
  ASSERT_TRUE(Ingest::create(c, &in).is_ok());
  comocap_range_measurement r[3];
  for (int i = 0; i < 3; ++i) {
    r[i] = COMOCAP_RANGE_MEASUREMENT_INIT;
    r[i].time = 0.3 - 0.1 * i;  // descending times
    r[i].from_id = 100 + static_cast<uint32_t>(i);
    r[i].to_id = 1000;
    r[i].range = 1.0;
    r[i].sigma = 0.002;
  }
  EXPECT_EQ(in->offer_unsequenced(0, r, 3), Ingest::Offer::Queued);
  EXPECT_EQ(in->offer_unsequenced(0, r, 2), Ingest::Offer::QueueFull);  // 3 + 2 > 4: none of it
  EXPECT_EQ(in->offer_unsequenced(0, r, 1), Ingest::Offer::Queued);     // the same again: no dedup
  EXPECT_EQ(in->queued(), 4u);
  EXPECT_EQ(in->high_water(), 4u);
  EXPECT_EQ(in->sender_stats()[0].queue_overflows, 2u);
  CollectingSink sink;
  EXPECT_EQ(in->drain(&sink), 4u);
  ASSERT_EQ(sink.applied.size(), 4u);
  EXPECT_EQ(sink.applied[0].from, 100u);
  EXPECT_EQ(sink.applied[1].from, 101u);
  EXPECT_EQ(sink.applied[2].from, 102u);
  EXPECT_EQ(sink.applied[3].from, 100u);
  EXPECT_EQ(in->sender_stats()[0].late, 0u);
  EXPECT_EQ(in->high_water(), 4u);  // a mark, not the current count
  EXPECT_EQ(in->queued(), 0u);
  // Reordering off needs push mode; a queue below a datagram needs datagrams off.
  c.mode = ApplyMode::Stepped;
  EXPECT_EQ(c.validate().code(), COMOCAP_ERROR_CONFIG_INVALID);
  c.mode = ApplyMode::Push;
  c.datagrams = true;
  EXPECT_EQ(c.validate().code(), COMOCAP_ERROR_CONFIG_INVALID);
}

TEST(Ingest, RefusedByTheFilterCountsAsInvalid) {
  SyntheticSession s({});
  auto tracker = testing::make_tracker(s.rig());
  auto in = make_ingest({7});
  const auto d = datagram(7, 1, {rm(0.1, 100, 1000), rm(0.1, 100, 4242), rm(0.1, 100, 100)});
  in->offer_datagram(d.data(), d.size());
  filter::TrackerSink sink(tracker.get());
  EXPECT_EQ(in->flush(&sink), 1u);
  const auto st = in->sender_stats()[0];
  EXPECT_EQ(st.applied, 1u);
  EXPECT_EQ(st.invalid, 2u);
}

TEST(Ingest, OpenSenderListLearnsSendersUpToItsCapacity) {
  IngestConfig c;
  c.max_senders = 2;
  std::unique_ptr<Ingest> in;
  ASSERT_TRUE(Ingest::create(c, &in).is_ok());
  for (uint32_t s : {5u, 6u, 7u}) {
    const auto d = datagram(s, 1, {rm(0.1, 100, 1000)});
    in->offer_datagram(d.data(), d.size());
  }
  EXPECT_EQ(in->sender_stats().size(), 2u);
  EXPECT_EQ(in->totals().unknown_sender, 1u);
}

TEST(Ingest, ClockRigAndTruthPacketsAreCountedNotApplied) {
  auto in = make_ingest({7});
  std::vector<unsigned char> d;
  encode_clock(7, 1, {100.0, -0.5, 3.0}, &d);
  EXPECT_EQ(in->offer_datagram(d.data(), d.size()), DecodeError::None);
  d.clear();
  const TruthRecord t{0.1, 100, Vec3(1, 2, 3)};
  encode_truth(7, 2, &t, 1, &d);
  in->offer_datagram(d.data(), d.size());
  d.clear();
  encode_rig(7, 3, "{}", &d);
  in->offer_datagram(d.data(), d.size());
  CollectingSink sink;
  in->flush(&sink);
  EXPECT_TRUE(sink.applied.empty());
  EXPECT_EQ(in->totals().other_packets, 3u);
  uint32_t sender = 0;
  ClockInfo clock;
  ASSERT_TRUE(in->last_clock(&sender, &clock));
  EXPECT_EQ(sender, 7u);
  EXPECT_EQ(clock.offset, -0.5);
}

TEST(Ingest, BadConfigIsRefused) {
  std::unique_ptr<Ingest> in;
  IngestConfig c;
  c.reorder_window = -1;
  EXPECT_EQ(Ingest::create(c, &in).code(), COMOCAP_ERROR_CONFIG_INVALID);
  c = IngestConfig();
  c.queue_capacity = 10;
  EXPECT_EQ(Ingest::create(c, &in).code(), COMOCAP_ERROR_CONFIG_INVALID);
  c = IngestConfig();
  c.senders = {1, 2, 1};
  EXPECT_EQ(Ingest::create(c, &in).code(), COMOCAP_ERROR_DUPLICATE_ID);
  EXPECT_EQ(in, nullptr);
}

// The heart of exact replay: the same records, however they arrive (reordered within the window,
// duplicated, resent), give the same estimates bit for bit.
TEST(Ingest, PerturbedArrivalGivesTheCleanStreamsEstimatesExactly) {
  SyntheticSession s({});
  const auto clean = testing::session_datagrams(s, 90);
  const double window = 0.05;  // 6 frames at 120 Hz
  auto run = [&](const std::vector<const testing::Datagram*>& order, size_t drain_every) {
    auto tracker = testing::make_tracker(s.rig());
    auto in = make_ingest(s.body_ids(), window);
    filter::TrackerSink sink(tracker.get());
    size_t k = 0;
    for (const testing::Datagram* d : order) {
      in->offer_datagram(d->bytes.data(), d->bytes.size());
      if (++k % drain_every == 0) in->drain(&sink);
    }
    in->flush(&sink);
    EXPECT_EQ(in->totals().all.applied, testing::record_count(clean));
    EXPECT_EQ(in->totals().all.late, 0u);
    return tracker;
  };
  std::vector<const testing::Datagram*> in_order;
  for (const auto& d : clean) in_order.push_back(&d);
  auto reference = run(in_order, 6);
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    auto shaken = testing::perturb(clean, 4.0, 0.1, 0.05, seed);
    auto got = run(shaken, 1 + seed * 3);
    testing::expect_identical(*reference, *got);
  }
}

TEST(Ingest, RecordsBeyondTheWindowAreLateAndCounted) {
  SyntheticSession s({});
  const auto clean = testing::session_datagrams(s, 30);
  auto in = make_ingest(s.body_ids(), 0.02);
  CollectingSink sink;
  // Hold back frame 5's datagrams until frame 20 has been seen.
  std::vector<const testing::Datagram*> held;
  size_t held_records = 0;
  for (const auto& d : clean) {
    if (d.frame == 5) {
      held.push_back(&d);
      held_records += d.records;
      continue;
    }
    in->offer_datagram(d.bytes.data(), d.bytes.size());
    in->drain(&sink);
    if (d.frame == 20 && !held.empty()) {
      for (auto* h : held) in->offer_datagram(h->bytes.data(), h->bytes.size());
      held.clear();
    }
  }
  in->flush(&sink);
  EXPECT_EQ(in->totals().all.late, held_records);
  EXPECT_EQ(sink.applied.size(), testing::record_count(clean) - held_records);
}

}  // namespace
}  // namespace comocap::io
