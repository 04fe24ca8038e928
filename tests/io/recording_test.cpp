#include "io/recording.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <thread>

#include "filter/tracker_sink.hpp"
#include "core/limits.hpp"
#include "io/source.hpp"
#include "io_helpers.hpp"

namespace comocap::io {
namespace {

std::string temp_path(const std::string& name) {
  return std::string(COMOCAP_BINARY_DIR) + "/io_test_" + std::to_string(::getpid()) + "_" + name;
}

std::vector<unsigned char> file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(in), {});
}

// Record k of a deterministic sequence, so a reader can check exactly which ones it got.
RangeMeasurement nth(uint64_t k) {
  return {static_cast<double>(k) * 1e-3, 100u + static_cast<uint32_t>(k % 3), 1000u + static_cast<uint32_t>(k % 4),
          1.0 + static_cast<double>(k % 1000) * 1e-3, 0.002, 0};
}

void expect_prefix(const Recording& rec, size_t at_least) {
  size_t k = 0;
  for (const auto& c : rec.chunks) {
    for (const auto& m : c.ranges) {
      const RangeMeasurement want = nth(k++);
      ASSERT_EQ(m.time, want.time) << "record " << k - 1;
      ASSERT_EQ(m.from, want.from);
      ASSERT_EQ(m.range, want.range);
    }
  }
  EXPECT_GE(k, at_least);
}

TEST(Recording, RoundTripWithRigTruthAndClock) {
  SyntheticSession s({});
  const std::string path = temp_path("roundtrip.cmrec");
  RecorderConfig cfg;
  cfg.max_chunk_records = 100;
  {
    std::unique_ptr<RecordingWriter> w;
    ASSERT_TRUE(RecordingWriter::create(path, s.rig(), cfg, &w).is_ok());
    for (uint64_t k = 0; k < 1050; ++k) ASSERT_TRUE(w->add_range(nth(k)).is_ok());
    ASSERT_TRUE(w->add_truth({0.5, 100, Vec3(1, 2, 3)}).is_ok());
    ASSERT_TRUE(w->add_clock({10.0, 0.5, 1.0}).is_ok());
  }
  Recording rec;
  const Status st = read_recording(path, &rec);
  ASSERT_TRUE(st.is_ok()) << st.message();
  ASSERT_TRUE(rec.has_rig);
  EXPECT_EQ(rec.rig.transceivers().size(), s.rig().transceivers().size());
  EXPECT_EQ(rec.chunks.size(), 11u);
  EXPECT_EQ(rec.range_count(), 1050u);
  expect_prefix(rec, 1050);
  ASSERT_EQ(rec.truth.size(), 1u);
  EXPECT_EQ(rec.truth[0].position, Vec3(1, 2, 3));
  ASSERT_EQ(rec.clocks.size(), 1u);
  EXPECT_EQ(rec.clocks[0].offset, 0.5);
  EXPECT_EQ(rec.skipped_bytes, 0u);
  std::remove(path.c_str());
}

TEST(Recording, EveryTornTailKeepsEveryCompleteChunk) {
  SyntheticSession s({});
  const std::string path = temp_path("torn.cmrec");
  RecorderConfig cfg;
  cfg.max_chunk_records = 10;
  {
    std::unique_ptr<RecordingWriter> w;
    ASSERT_TRUE(RecordingWriter::create(path, s.rig(), cfg, &w).is_ok());
    for (uint64_t k = 0; k < 50; ++k) ASSERT_TRUE(w->add_range(nth(k)).is_ok());
  }
  const auto bytes = file_bytes(path);
  Recording whole;
  ASSERT_TRUE(parse_recording(bytes.data(), bytes.size(), path, &whole).is_ok());
  const size_t chunk_bytes = kPacketOverhead + 10 * kRangeRecordBytes;
  const size_t rig_bytes = bytes.size() - 5 * chunk_bytes;
  for (size_t n = rig_bytes; n <= bytes.size(); ++n) {
    Recording rec;
    const Status st = parse_recording(bytes.data(), n, "cut", &rec);
    ASSERT_TRUE(st.is_ok()) << n << ": " << st.message();
    const size_t complete = (n - rig_bytes) / chunk_bytes;
    ASSERT_EQ(rec.chunks.size(), complete) << "cut at " << n;
    ASSERT_EQ(rec.skipped_bytes, (n - rig_bytes) % chunk_bytes) << "cut at " << n;
    expect_prefix(rec, complete * 10);
  }
  // Not even a rig chunk: a clear error naming the file.
  Recording rec;
  const Status st = parse_recording(bytes.data(), rig_bytes - 1, "short.cmrec", &rec);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_TRUNCATED);
  EXPECT_NE(st.message().find("short.cmrec"), std::string::npos);
  std::remove(path.c_str());
}

TEST(Recording, CorruptMiddleChunkIsSkippedAndReported) {
  SyntheticSession s({});
  const std::string path = temp_path("corrupt.cmrec");
  RecorderConfig cfg;
  cfg.max_chunk_records = 10;
  {
    std::unique_ptr<RecordingWriter> w;
    ASSERT_TRUE(RecordingWriter::create(path, s.rig(), cfg, &w).is_ok());
    for (uint64_t k = 0; k < 50; ++k) ASSERT_TRUE(w->add_range(nth(k)).is_ok());
  }
  auto bytes = file_bytes(path);
  const size_t chunk_bytes = kPacketOverhead + 10 * kRangeRecordBytes;
  const size_t third = bytes.size() - 3 * chunk_bytes;
  bytes[third + 100] ^= 0xFF;
  Recording rec;
  ASSERT_TRUE(parse_recording(bytes.data(), bytes.size(), path, &rec).is_ok());
  EXPECT_EQ(rec.chunks.size(), 4u);
  EXPECT_EQ(rec.skipped_bytes, chunk_bytes);
  EXPECT_EQ(rec.skipped_regions, 1u);
  EXPECT_EQ(rec.first_skip_offset, third);
  EXPECT_NE(rec.first_skip_reason.find("CRC"), std::string::npos);
  std::remove(path.c_str());
}

TEST(Recording, NotARecordingIsRefusedClearly) {
  Recording rec;
  const std::string text = "hello, this is not a recording at all";
  Status st = parse_recording(reinterpret_cast<const unsigned char*>(text.data()), text.size(), "x.txt", &rec);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_FORMAT_MAGIC);
  EXPECT_NE(st.message().find("x.txt"), std::string::npos);
  st = read_recording(temp_path("does-not-exist"), &rec);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_FILE_IO);
  std::vector<unsigned char> d;
  const RangeMeasurement m = nth(0);
  encode_ranges(1, 0, &m, 1, &d);  // a valid packet, but no rig first
  st = parse_recording(d.data(), d.size(), "norig", &rec);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_PARSE);
}

// A recording larger than kMaxRecordingFileBytes is refused by its size, before a byte is read or
// a buffer of that size is allocated (a sparse file: no disk used).
TEST(Recording, FilesBeyondTheLimitAreRefusedBeforeReading) {
  const std::string path = temp_path("huge.cmrec");
  {
    std::ofstream out(path, std::ios::binary);
    out << "CMRC";
  }
  ASSERT_EQ(truncate(path.c_str(), static_cast<off_t>(limits::kMaxRecordingFileBytes) + 1), 0);
  Recording rec;
  const Status st = read_recording(path, &rec);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_FILE_IO);
  EXPECT_NE(st.message().find(path + ": the file has 1073741825 bytes, at most 1073741824 (limits::kMaxRecordingFileBytes)"),
            std::string::npos) << st.message();
  std::remove(path.c_str());
}

TEST(Recording, BadWriterArgumentsAreRefused) {
  SyntheticSession s({});
  std::unique_ptr<RecordingWriter> w;
  RecorderConfig cfg;
  cfg.flush_period = -1;
  EXPECT_EQ(RecordingWriter::create(temp_path("x"), s.rig(), cfg, &w).code(), COMOCAP_ERROR_CONFIG_INVALID);
  EXPECT_EQ(RecordingWriter::create("/nonexistent-dir/x.cmrec", s.rig(), RecorderConfig(), &w).code(),
            COMOCAP_ERROR_FILE_IO);
}

// Live tracking recorded, then the recording replayed twice: three identical trackers.
TEST(Recording, ReplayIsBitIdenticalToTheLiveRunEveryTime) {
  SyntheticSession s({});
  const auto clean = testing::session_datagrams(s, 60);
  const std::string path = temp_path("replay.cmrec");
  IngestConfig ic;
  ic.senders = s.body_ids();
  ic.reorder_window = 0.02;
  auto live = testing::make_tracker(s.rig());
  {
    std::unique_ptr<Ingest> in;
    ASSERT_TRUE(Ingest::create(ic, &in).is_ok());
    std::unique_ptr<RecordingWriter> w;
    RecorderConfig rc;
    rc.max_chunk_records = 37;
    ASSERT_TRUE(RecordingWriter::create(path, s.rig(), rc, &w).is_ok());
    in->set_observer(w.get());
    filter::TrackerSink sink(live.get());
    for (const auto& d : testing::perturb(clean, 2.0, 0.1, 0.0, 5)) {
      in->offer_datagram(d->bytes.data(), d->bytes.size());
      in->drain(&sink);
    }
    in->flush(&sink);
  }
  for (int run = 0; run < 2; ++run) {
    SourceConfig sc;
    std::unique_ptr<Source> src;
    const Status st = Source::create("file://" + path, sc, &src);
    ASSERT_TRUE(st.is_ok()) << st.message();
    ASSERT_TRUE(src->recording()->has_rig);
    auto replayed = testing::make_tracker(src->recording()->rig);
    filter::TrackerSink sink(replayed.get());
    comocap_result r = COMOCAP_SUCCESS;
    int guard = 0;
    while (r == COMOCAP_SUCCESS && ++guard < 100000) r = src->drain(&sink, 100, nullptr);
    EXPECT_EQ(r, COMOCAP_END_OF_STREAM);
    EXPECT_EQ(src->ingest().totals().all.applied, testing::record_count(clean));
    testing::expect_identical(*live, *replayed);
  }
  std::remove(path.c_str());
}

TEST(Recording, RealtimeReplayIsPacedByTheTimestamps) {
  SyntheticSession s({});
  const auto clean = testing::session_datagrams(s, 60);  // 0.5 s at 120 Hz
  const std::string path = temp_path("paced.cmrec");
  {
    std::unique_ptr<RecordingWriter> w;
    ASSERT_TRUE(RecordingWriter::create(path, s.rig(), RecorderConfig(), &w).is_ok());
    std::vector<RangeMeasurement> r;
    for (int f = 1; f <= 60; ++f) {
      r.clear();
      for (size_t i = 0; i < s.body_ids().size(); ++i) s.sender_ranges(f, i, &r);
      for (const auto& m : r) w->add_range(m);
      w->flush();  // one chunk per frame, so pacing has chunks to hold back
    }
  }
  SourceConfig sc;
  sc.realtime = true;
  std::unique_ptr<Source> src;
  ASSERT_TRUE(Source::create("file://" + path, sc, &src).is_ok());
  testing::CollectingSink sink;
  const auto start = std::chrono::steady_clock::now();
  size_t first = 0;
  ASSERT_EQ(src->drain(&sink, 0, &first), COMOCAP_SUCCESS);
  EXPECT_LT(first, testing::record_count(clean) / 2);  // not everything at once
  while (src->drain(&sink, 0, nullptr) == COMOCAP_SUCCESS) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(wall, (59.0 / 120.0) * 0.95);  // never faster than the timestamps
  EXPECT_EQ(sink.applied.size(), testing::record_count(clean));
  std::remove(path.c_str());
}

// A recorder killed with SIGKILL mid-session: the file opens and holds every record of every
// chunk the recorder had written (reported through a pipe before the kill).
TEST(Recording, SigkilledRecorderLosesAtMostTheUnflushedChunk) {
  SyntheticSession s({});
  const std::string path = temp_path("killed.cmrec");
  int pipefd[2];
  ASSERT_EQ(::pipe(pipefd), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(pipefd[0]);
    RecorderConfig cfg;
    cfg.flush_period = 0.002;
    cfg.max_chunk_records = 500;
    std::unique_ptr<RecordingWriter> w;
    if (!RecordingWriter::create(path, s.rig(), cfg, &w).is_ok()) ::_exit(3);
    uint64_t reported = 0;
    for (uint64_t k = 0;; ++k) {
      if (!w->add_range(nth(k)).is_ok()) ::_exit(4);
      if (w->records_written() != reported) {
        reported = w->records_written();
        if (::write(pipefd[1], &reported, sizeof reported) != sizeof reported) ::_exit(5);
      }
      if (k % 64 == 0) ::usleep(100);
    }
  }
  ::close(pipefd[1]);
  uint64_t flushed = 0, reports = 0, value = 0;
  while (reports < 30 && ::read(pipefd[0], &value, sizeof value) == sizeof value) {
    flushed = value;
    ++reports;
  }
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int status = 0;
  ::waitpid(child, &status, 0);
  ::close(pipefd[0]);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  ASSERT_EQ(reports, 30u);
  Recording rec;
  const Status st = read_recording(path, &rec);
  ASSERT_TRUE(st.is_ok()) << st.message();
  EXPECT_TRUE(rec.has_rig);
  expect_prefix(rec, flushed);
  EXPECT_LE(rec.skipped_regions, 1u);  // at most a torn tail
  EXPECT_LE(rec.skipped_bytes, kPacketOverhead + 500 * kRangeRecordBytes);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace comocap::io
