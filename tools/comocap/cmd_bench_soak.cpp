// `comocap bench soak --seconds N [--json FILE]`: a long live run, then its exact replay.
//
//  1. Live: a synthetic room (2 users x 13 transceivers, 4 anchors, every pair ranged at 120 Hz: the
//     paper's 429 ranges a frame) is encoded to the wire format and sent by a sender thread as UDP
//     datagrams to a udp://127.0.0.1 source, one per transceiver per frame in its time slot, with
//     garbage datagrams mixed in (1 in --garbage-every of all datagrams sent: random bytes,
//     truncated packets, bad CRC, wrong magic, wrong version, record counts and payload lengths
//     beyond the packet, non-finite values). The engine (this thread) drains the source into a
//     tracker in stepped mode while the source's recorder writes every applied record to recording
//     files (a new file every --segment-seconds). The process's RSS is sampled throughout.
//  2. Replay: the recording files, in order, through a fresh tracker with the same configuration
//     and start.
// Reported: RSS first / max / last and its slope after warm-up, records sent / received / lost,
// garbage sent and refused by reason, and a digest of the final state (mean and covariance) live
// and on replay. Lost records, garbage not refused for its reason, differing digests or a slope
// above --max-slope make the command exit 1 with the reason. Loopback only, bounded in time.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "filter/tracker.hpp"
#include "io/crc32.hpp"
#include "filter/tracker_sink.hpp"
#include "io/recording.hpp"
#include "io/source.hpp"
#include "io/udp.hpp"
#include "lab/synthetic.hpp"

namespace {

namespace io = comocap::io;
namespace filter = comocap::filter;
using Clock = std::chrono::steady_clock;

struct SoakOptions {
  double seconds = 60.0;
  std::string json, record_dir;
  int port = 0;
  int garbage_every = 4;
  int lose_every = 0;  // fault injection: every Nth valid datagram is counted as sent but not sent
  double max_slope = 2.0;  // MB/min after warm-up
  double segment_seconds = 30.0;
  uint64_t seed = 1;
};

// ---- memory -------------------------------------------------------------------------------------

// Resident set size from /proc/self/statm (MB); no heap allocation.
double rss_mb() {
  const int fd = ::open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return NAN;
  char buf[128];
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return NAN;
  buf[n] = 0;
  unsigned long long size = 0, resident = 0;
  if (std::sscanf(buf, "%llu %llu", &size, &resident) != 2) return NAN;
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

struct Sample {
  double t, mb;
};

// Least-squares slope of the samples at or after `from` seconds, in MB per minute.
double slope_mb_per_min(const std::vector<Sample>& s, double from, size_t* used) {
  double n = 0, st = 0, sm = 0, stt = 0, stm = 0;
  for (const Sample& x : s) {
    if (x.t < from) continue;
    n += 1;
    st += x.t;
    sm += x.mb;
    stt += x.t * x.t;
    stm += x.t * x.mb;
  }
  *used = static_cast<size_t>(n);
  const double den = n * stt - st * st;
  if (n < 2 || den <= 0) return NAN;
  return (n * stm - st * sm) / den * 60.0;
}

// ---- garbage ------------------------------------------------------------------------------------

enum class Garbage { RandomBytes, Truncated, BadCrc, WrongMagic, WrongVersion, CountBeyondPayload,
                     PayloadBeyondLimit, NonFinite, Kinds };
constexpr size_t kGarbageKinds = static_cast<size_t>(Garbage::Kinds);
const char* garbage_name(Garbage g) {
  switch (g) {
    case Garbage::RandomBytes: return "random_bytes";
    case Garbage::Truncated: return "truncated";
    case Garbage::BadCrc: return "bad_crc";
    case Garbage::WrongMagic: return "wrong_magic";
    case Garbage::WrongVersion: return "wrong_version";
    case Garbage::CountBeyondPayload: return "record_count_beyond_payload";
    case Garbage::PayloadBeyondLimit: return "payload_length_beyond_limit";
    case Garbage::NonFinite: return "non_finite_range";
    case Garbage::Kinds: break;
  }
  return "?";
}
// The JSON key of each decoder reason.
const char* reason_key(io::DecodeError e) {
  switch (e) {
    case io::DecodeError::None: return "none";
    case io::DecodeError::Truncated: return "truncated";
    case io::DecodeError::Oversized: return "oversized";
    case io::DecodeError::Magic: return "magic";
    case io::DecodeError::Version: return "version";
    case io::DecodeError::Checksum: return "checksum";
    case io::DecodeError::Malformed: return "malformed";
  }
  return "?";
}

void put32(std::vector<unsigned char>& b, size_t at, uint32_t v) { std::memcpy(b.data() + at, &v, 4); }
void reseal(std::vector<unsigned char>& b) {  // a fresh CRC over everything before it
  put32(b, b.size() - io::kCrcBytes, io::crc32(b.data(), b.size() - io::kCrcBytes));
}

// Turns a copy of the valid datagram `good` into garbage of kind g in `out` (capacity reserved by
// the caller: no allocation) and returns the reason the decoder must give.
io::DecodeError make_garbage(Garbage g, const std::vector<unsigned char>& good, std::mt19937_64& rng,
                             std::vector<unsigned char>* out) {
  auto uniform = [&rng](uint64_t lo, uint64_t hi) { return std::uniform_int_distribution<uint64_t>(lo, hi)(rng); };
  std::vector<unsigned char>& b = *out;
  b.assign(good.begin(), good.end());
  switch (g) {
    case Garbage::RandomBytes: {
      b.resize(uniform(1, 1500));
      for (auto& c : b) c = static_cast<unsigned char>(uniform(0, 255));
      if (b.size() < 4) return io::DecodeError::Truncated;
      uint32_t m;
      std::memcpy(&m, b.data(), 4);
      if (m == io::kMagic) b[0] ^= 0xff;
      return io::DecodeError::Magic;
    }
    case Garbage::Truncated:
      b.resize(uniform(1, good.size() - 1));
      return io::DecodeError::Truncated;
    case Garbage::BadCrc:
      b[uniform(io::kHeaderBytes, b.size() - 1)] ^= static_cast<unsigned char>(1u << uniform(0, 7));
      return io::DecodeError::Checksum;
    case Garbage::WrongMagic:
      b[uniform(0, 3)] ^= static_cast<unsigned char>(uniform(1, 255));
      return io::DecodeError::Magic;
    case Garbage::WrongVersion: {
      uint16_t v = static_cast<uint16_t>(uniform(0, 65535));
      if (v == io::kFormatVersion) v = static_cast<uint16_t>(v + 1);
      std::memcpy(b.data() + 4, &v, 2);
      reseal(b);
      return io::DecodeError::Version;
    }
    case Garbage::CountBeyondPayload: {
      uint32_t count;
      std::memcpy(&count, b.data() + 16, 4);
      put32(b, 16, static_cast<uint32_t>(uniform(count + 1ull, 0xffffffffull)));
      reseal(b);
      return io::DecodeError::Malformed;
    }
    case Garbage::PayloadBeyondLimit:
      put32(b, 20, static_cast<uint32_t>(uniform(io::kMaxDatagramBytes - io::kPacketOverhead + 1, 0xffffffffull)));
      reseal(b);
      return io::DecodeError::Oversized;
    case Garbage::NonFinite: {
      uint32_t count;
      std::memcpy(&count, b.data() + 16, 4);
      const double nan = std::nan("");
      std::memcpy(b.data() + io::kHeaderBytes + uniform(0, count - 1) * io::kRangeRecordBytes + 16, &nan, 8);
      reseal(b);
      return io::DecodeError::Malformed;
    }
    case Garbage::Kinds: break;
  }
  return io::DecodeError::None;
}

// ---- the sender ---------------------------------------------------------------------------------

struct SenderResult {
  uint64_t records = 0, datagrams = 0, garbage = 0, send_errors = 0;
  uint64_t garbage_by_kind[kGarbageKinds] = {};
  uint64_t expected_by_reason[io::kDecodeErrorCount] = {};
  std::string first_error;
};

// Sends `frames` frames at `rate`, each transceiver in its own slot of the frame, and after every
// (every - 1) valid datagrams one garbage datagram. Encodes as it goes into reused buffers.
void send_session(const io::SyntheticSession& session, int frames, double rate, int every, int lose_every,
                  uint64_t seed, io::UdpSender* tx, const std::atomic<bool>& stop, SenderResult* out) {
  std::vector<comocap::RangeMeasurement> ranges;
  ranges.reserve(session.ranges_per_frame());
  std::vector<unsigned char> good, bad;
  good.reserve(io::kMaxDatagramBytes);
  bad.reserve(io::kMaxDatagramBytes);
  std::mt19937_64 rng(seed);
  const size_t slots = session.body_ids().size();
  int since_garbage = 0;
  uint64_t valid = 0;
  const auto start = Clock::now();
  for (int f = 1; f <= frames && !stop.load(std::memory_order_relaxed); ++f) {
    for (size_t i = 0; i < slots; ++i) {
      const double when = (static_cast<double>(f) + static_cast<double>(i) / static_cast<double>(slots)) / rate;
      std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(when)));
      ranges.clear();
      session.sender_ranges(f, i, &ranges);
      good.clear();
      io::encode_ranges(session.body_ids()[i], static_cast<uint32_t>(f), ranges.data(), ranges.size(), &good);
      if ((lose_every > 0 && ++valid % static_cast<uint64_t>(lose_every) == 0) || tx->send(good.data(), good.size())) {
        out->records += ranges.size();
        ++out->datagrams;
      } else if (out->send_errors++ == 0) {
        out->first_error = tx->last_error();
      }
      if (every > 0 && ++since_garbage == every - 1) {
        since_garbage = 0;
        const auto kind = static_cast<Garbage>(std::uniform_int_distribution<size_t>(0, kGarbageKinds - 1)(rng));
        const io::DecodeError reason = make_garbage(kind, good, rng, &bad);
        if (tx->send(bad.data(), bad.size())) {
          ++out->garbage;
          ++out->garbage_by_kind[static_cast<size_t>(kind)];
          ++out->expected_by_reason[static_cast<size_t>(reason)];
        } else if (out->send_errors++ == 0) {
          out->first_error = tx->last_error();
        }
      }
    }
  }
}

// ---- the tracker ---------------------------------------------------------------------------------

std::unique_ptr<comocap::filter::Tracker> make_tracker(const comocap::Rig& rig, const io::SyntheticSession& session) {
  std::unique_ptr<comocap::filter::Tracker> t;
  const comocap::Status s = comocap::filter::Tracker::create(rig, comocap::filter::TrackerConfig{}, &t);
  if (!s) throw std::runtime_error(s.message());
  // Started at the truth of t = 0 (1 cm, 0.3 m/s): the soak is about running, not initialising.
  for (size_t i = 0; i < session.body_ids().size(); ++i) {
    t->set_initial_state(session.body_ids()[i], session.position(i, 0.0), comocap::Vec3::Zero(), 0.01, 0.3);
  }
  return t;
}

// FNV-1a (64 bit) over the bytes of the state, its covariance and the tracker's time.
std::string state_digest(const comocap::filter::Tracker& t) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
  };
  const Eigen::VectorXd x = t.state();
  const Eigen::MatrixXd P = t.covariance();
  const double time = t.time();
  mix(x.data(), sizeof(double) * static_cast<size_t>(x.size()));
  mix(P.data(), sizeof(double) * static_cast<size_t>(P.size()));
  mix(&time, sizeof time);
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

double max_abs_difference(const comocap::filter::Tracker& a, const comocap::filter::Tracker& b) {
  if (a.state().size() != b.state().size()) return INFINITY;
  const double dx = (a.state() - b.state()).cwiseAbs().maxCoeff();
  const double dp = (a.covariance() - b.covariance()).cwiseAbs().maxCoeff();
  return std::max(dx, dp);
}

// RMS of the live estimates against the synthetic truth at the tracker's time (mm).
double rms_error_mm(const comocap::filter::Tracker& t, const io::SyntheticSession& session) {
  double sq = 0;
  size_t n = 0;
  for (size_t i = 0; i < session.body_ids().size(); ++i) {
    comocap::filter::TransceiverEstimate e;
    if (!t.estimate(session.body_ids()[i], &e) || !e.initialised) continue;
    sq += (e.position - session.position(i, t.time())).squaredNorm();
    ++n;
  }
  return n ? 1000.0 * std::sqrt(sq / static_cast<double>(n)) : NAN;
}

// ---- the run -------------------------------------------------------------------------------------

struct Joiner {  // stops and joins the sender thread on every way out
  std::atomic<bool>* stop;
  std::thread* thread;
  ~Joiner() {
    stop->store(true);
    if (thread->joinable()) thread->join();
  }
};

std::string segment_path(const std::string& dir, size_t k) {
  char name[32];
  std::snprintf(name, sizeof name, "soak-%04zu.cmcr", k);
  return dir + "/" + name;
}

int run_soak(const SoakOptions& o) {
  constexpr double kRate = 120.0;
  if (o.garbage_every == 1) {
    std::fprintf(stderr, "bench soak: --garbage-every 1 would send nothing but garbage (0: none, 2 or more)\n");
    return comocap::tool::kExitBadInput;
  }
  io::SyntheticConfig sc;
  sc.users = 2;
  sc.per_user = 13;
  sc.anchors = 4;
  sc.rate = kRate;
  sc.seed = o.seed;
  const io::SyntheticSession session(sc);
  const int frames = static_cast<int>(std::lround(o.seconds * kRate));

  // Where the recording goes: the named folder (kept), or a private temporary one (removed).
  std::string dir = o.record_dir;
  const bool keep = !dir.empty();
  if (keep) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
      std::fprintf(stderr, "bench soak: %s: cannot create: %s\n", dir.c_str(), ec.message().c_str());
      return comocap::tool::kExitBadInput;
    }
  } else {
    std::string tmpl = (std::filesystem::temp_directory_path() / "comocap-soak-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) {
      std::fprintf(stderr, "bench soak: %s: cannot create a temporary folder\n", tmpl.c_str());
      return comocap::tool::kExitFailure;
    }
    dir = tmpl;
  }
  struct Cleanup {
    std::string dir;
    bool keep;
    ~Cleanup() {
      std::error_code ec;
      if (!keep) std::filesystem::remove_all(dir, ec);
    }
  } cleanup{dir, keep};

  io::SourceConfig cfg;
  cfg.ingest.mode = io::ApplyMode::Stepped;  // what the tracker computes depends only on the records
  cfg.ingest.reorder_window = 0.02;
  cfg.ingest.queue_capacity = 1u << 18;  // 5 s of this scene: the engine may fall behind for a while
  cfg.ingest.senders = session.body_ids();
  std::unique_ptr<io::Source> source;
  comocap::Status s = io::Source::create("udp://127.0.0.1:" + std::to_string(o.port), cfg, &source);
  if (!s) {
    std::fprintf(stderr, "bench soak: %s\n", s.message().c_str());
    return comocap::tool::kExitFailure;
  }
  std::unique_ptr<io::UdpSender> tx;
  s = io::UdpSender::create({"127.0.0.1", source->local_port()}, &tx);
  if (!s) {
    std::fprintf(stderr, "bench soak: %s\n", s.message().c_str());
    return comocap::tool::kExitFailure;
  }
  std::unique_ptr<comocap::filter::Tracker> live = make_tracker(session.rig(), session);
  filter::TrackerSink sink(live.get());
  io::RecorderConfig rc;
  std::vector<std::string> segments;
  std::unique_ptr<io::RecordingWriter> writer;
  uint64_t records_recorded = 0;
  std::string recorder_error;
  auto close_segment = [&] {
    if (!writer) return;
    source->ingest().set_observer(nullptr);
    const comocap::Status f = writer->flush();
    if (!f && recorder_error.empty()) recorder_error = f.message();
    records_recorded += writer->records_written();
    writer.reset();
  };
  auto open_segment = [&] {
    close_segment();
    segments.push_back(segment_path(dir, segments.size()));
    const comocap::Status c = io::RecordingWriter::create(segments.back(), session.rig(), rc, &writer);
    if (!c) throw std::runtime_error(c.message());
    source->ingest().set_observer(writer.get());
  };
  open_segment();

  std::printf("bench soak: %.0f s live, 2 users x 13 transceivers + 4 anchors at 120 Hz (%zu records/frame, "
              "%zu datagrams/frame), 1 in %d datagrams garbage, udp://127.0.0.1:%u\n",
              o.seconds, session.ranges_per_frame(), session.body_ids().size(), o.garbage_every,
              static_cast<unsigned>(source->local_port()));
  std::fflush(stdout);

  const double interval = std::min(1.0, o.seconds / 40.0);
  const double warmup = std::min(60.0, 0.25 * o.seconds);
  std::vector<Sample> samples;
  samples.reserve(static_cast<size_t>(o.seconds / interval) + 64);
  SenderResult sent;
  std::atomic<bool> stop{false}, sender_done{false};
  const auto t0 = Clock::now();
  auto since = [&t0] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  samples.push_back({0.0, rss_mb()});
  std::thread sender([&] {
    send_session(session, frames, kRate, o.garbage_every, o.lose_every, o.seed, tx.get(), stop, &sent);
    sender_done.store(true);
  });
  Joiner joiner{&stop, &sender};
  double next_sample = interval, next_segment = o.segment_seconds, settle_from = -1.0;
  bool timed_out = false;
  while (true) {
    source->ingest().wait(0.005);
    source->drain(&sink, 0, nullptr);
    const double now = since();
    if (now >= next_sample) {
      samples.push_back({now, rss_mb()});
      next_sample += interval;
    }
    if (now >= next_segment) {
      open_segment();
      next_segment += o.segment_seconds;
    }
    if (sender_done.load()) {
      if (settle_from < 0) settle_from = now;
      // Everything sent has arrived (valid or refused) and been drained, or 3 s have passed.
      if (source->ingest().totals().datagrams >= sent.datagrams + sent.garbage && source->ingest().queued() == 0) break;
      if (now - settle_from > 3.0) break;
    }
    if (now > o.seconds + 30.0) {  // the sender cannot keep the pace: give up, bounded in time
      timed_out = true;
      break;
    }
  }
  stop.store(true);
  sender.join();
  source->finish(&sink);
  samples.push_back({since(), rss_mb()});
  const double live_seconds = since();
  close_segment();
  const io::IngestTotals totals = source->ingest().totals();
  const std::string digest_live = state_digest(*live);
  const double live_rms_mm = rms_error_mm(*live, session);
  source.reset();  // stops the network thread

  // Replay: the recording's files in order through a fresh tracker.
  const auto r0 = Clock::now();
  std::unique_ptr<comocap::filter::Tracker> replay;
  uint64_t replayed = 0, replay_skipped_bytes = 0;
  double replay_max_mb = 0;
  std::string replay_error;
  for (size_t k = 0; k < segments.size() && replay_error.empty(); ++k) {
    io::SourceConfig rcfg;
    rcfg.ingest.mode = io::ApplyMode::Stepped;
    rcfg.ingest.reorder_window = cfg.ingest.reorder_window;
    std::unique_ptr<io::Source> file;
    s = io::Source::create("file://" + segments[k], rcfg, &file);
    if (!s) {
      replay_error = s.message();
      break;
    }
    if (!replay) replay = make_tracker(file->recording()->rig, session);
    replay_skipped_bytes += file->recording()->skipped_bytes;
    filter::TrackerSink rs(replay.get());
    size_t n = 0;
    while (file->drain(&rs, 0, &n) != COMOCAP_END_OF_STREAM) replayed += n;
    replayed += n;
    replayed += file->finish(&rs);
    replay_max_mb = std::max(replay_max_mb, rss_mb());
  }
  const double replay_seconds = std::chrono::duration<double>(Clock::now() - r0).count();
  const std::string digest_replay = replay ? state_digest(*replay) : std::string("none");
  const double difference = replay ? max_abs_difference(*live, *replay) : INFINITY;

  // The figures.
  double mem_max = 0;
  for (const Sample& x : samples) mem_max = std::max(mem_max, x.mb);
  size_t slope_samples = 0;
  const double slope = slope_mb_per_min(samples, warmup, &slope_samples);
  const uint64_t received = totals.all.received;
  const uint64_t lost = sent.records > received ? sent.records - received : 0;
  const uint64_t dropped = totals.all.late + totals.all.duplicate + totals.all.queue_overflows + totals.all.invalid;
  const bool equal = replay && digest_live == digest_replay && difference == 0.0;

  std::vector<std::string> failures;
  auto fail = [&failures](const std::string& why) { failures.push_back(why); };
  if (timed_out) fail("the live run did not finish within " + std::to_string(o.seconds + 30.0) + " s");
  if (sent.send_errors) fail(std::to_string(sent.send_errors) + " datagrams could not be sent (" + sent.first_error + ")");
  if (lost) fail(std::to_string(lost) + " of " + std::to_string(sent.records) + " records lost");
  if (received > sent.records) fail("received " + std::to_string(received) + " records, more than the " +
                                    std::to_string(sent.records) + " sent: garbage was accepted");
  if (dropped) {
    fail(std::to_string(dropped) + " received records not applied (late " + std::to_string(totals.all.late) +
         ", duplicate " + std::to_string(totals.all.duplicate) + ", queue overflow " +
         std::to_string(totals.all.queue_overflows) + ", refused by the tracker " + std::to_string(totals.all.invalid) + ")");
  }
  if (totals.all.malformed != sent.garbage) {
    fail(std::to_string(totals.all.malformed) + " datagrams refused, " + std::to_string(sent.garbage) + " garbage sent");
  }
  for (size_t r = 1; r < io::kDecodeErrorCount; ++r) {
    if (totals.rejected[r] != sent.expected_by_reason[r]) {
      fail(std::string("refused as ") + reason_key(static_cast<io::DecodeError>(r)) + ": " +
           std::to_string(totals.rejected[r]) + ", expected " + std::to_string(sent.expected_by_reason[r]));
    }
  }
  if (!recorder_error.empty()) fail("recorder: " + recorder_error);
  if (records_recorded != totals.all.applied) {
    fail("recorded " + std::to_string(records_recorded) + " of " + std::to_string(totals.all.applied) + " applied records");
  }
  if (!replay_error.empty()) fail("replay: " + replay_error);
  if (replayed != records_recorded) {
    fail("replay applied " + std::to_string(replayed) + " of " + std::to_string(records_recorded) + " recorded records");
  }
  if (!equal) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "live and replay differ: digest %s against %s, max |difference| %.3g",
                  digest_live.c_str(), digest_replay.c_str(), difference);
    fail(buf);
  }
  if (!std::isfinite(slope)) {
    fail("too few memory samples after the " + std::to_string(warmup) + " s warm-up for a slope");
  } else if (slope > o.max_slope) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "memory grows %.3f MB/min after warm-up, above the limit of %.3f", slope, o.max_slope);
    fail(buf);
  }

  std::printf("  memory (RSS): first %.1f MB, max %.1f MB, last %.1f MB; slope after %.0f s warm-up %.3f MB/min "
              "(limit %.3f, %zu samples)\n",
              samples.front().mb, mem_max, samples.back().mb, warmup, slope, o.max_slope, slope_samples);
  std::printf("  records: %llu sent, %llu received, %llu lost, %llu applied, %llu recorded in %zu files, %llu replayed\n",
              static_cast<unsigned long long>(sent.records), static_cast<unsigned long long>(received),
              static_cast<unsigned long long>(lost), static_cast<unsigned long long>(totals.all.applied),
              static_cast<unsigned long long>(records_recorded), segments.size(),
              static_cast<unsigned long long>(replayed));
  std::printf("  garbage: %llu sent, %llu refused (", static_cast<unsigned long long>(sent.garbage),
              static_cast<unsigned long long>(totals.all.malformed));
  for (size_t r = 1; r < io::kDecodeErrorCount; ++r) {
    std::printf("%s%s %llu", r > 1 ? ", " : "", reason_key(static_cast<io::DecodeError>(r)),
                static_cast<unsigned long long>(totals.rejected[r]));
  }
  std::printf(")\n  state: live %s, replay %s, max |difference| %.3g -> %s; live error against truth %.2f mm RMS\n",
              digest_live.c_str(), digest_replay.c_str(), difference, equal ? "equal" : "DIFFERENT", live_rms_mm);
  std::printf("  live %.1f s, replay %.1f s\n", live_seconds, replay_seconds);

  nlohmann::json doc;
  doc["seconds"] = o.seconds;
  doc["live_seconds"] = live_seconds;
  doc["replay_seconds"] = replay_seconds;
  doc["memory_first_mb"] = samples.front().mb;
  doc["memory_max_mb"] = mem_max;
  doc["memory_last_mb"] = samples.back().mb;
  doc["memory_slope_mb_per_min"] = std::isfinite(slope) ? nlohmann::json(slope) : nlohmann::json(nullptr);
  doc["memory_slope_limit_mb_per_min"] = o.max_slope;
  doc["memory_warmup_seconds"] = warmup;
  doc["memory_sample_interval_seconds"] = interval;
  nlohmann::json mem = nlohmann::json::array();
  for (const Sample& x : samples) mem.push_back({x.t, x.mb});
  doc["memory_samples_s_mb"] = mem;
  doc["memory_replay_max_mb"] = replay_max_mb;
  doc["records_sent"] = sent.records;
  doc["records_received"] = received;
  doc["records_lost"] = lost;
  doc["records_applied"] = totals.all.applied;
  doc["records_dropped_after_receipt"] = dropped;
  doc["records_recorded"] = records_recorded;
  doc["records_replayed"] = replayed;
  doc["recording_files"] = segments.size();
  doc["recording_skipped_bytes"] = replay_skipped_bytes;
  doc["datagrams_sent"] = sent.datagrams;
  doc["datagrams_received"] = totals.datagrams;
  doc["garbage_sent"] = sent.garbage;
  doc["garbage_rejected"] = totals.all.malformed;
  doc["garbage_every"] = o.garbage_every;
  nlohmann::json kinds, by_reason, expected;
  for (size_t k = 0; k < kGarbageKinds; ++k) kinds[garbage_name(static_cast<Garbage>(k))] = sent.garbage_by_kind[k];
  for (size_t r = 1; r < io::kDecodeErrorCount; ++r) {
    by_reason[reason_key(static_cast<io::DecodeError>(r))] = totals.rejected[r];
    expected[reason_key(static_cast<io::DecodeError>(r))] = sent.expected_by_reason[r];
  }
  doc["garbage_sent_by_kind"] = kinds;
  doc["garbage_rejected_by_reason"] = by_reason;
  doc["garbage_expected_by_reason"] = expected;
  doc["digest_live"] = digest_live;
  doc["digest_replay"] = digest_replay;
  doc["live_replay_max_abs_difference"] = difference;
  doc["live_replay_equal"] = equal;
  doc["live_rms_error_mm"] = live_rms_mm;
  doc["scene"] = {{"users", sc.users}, {"transceivers_per_user", sc.per_user}, {"anchors", sc.anchors},
                  {"rate_hz", kRate}, {"records_per_frame", session.ranges_per_frame()}};
  doc["ok"] = failures.empty();
  doc["failures"] = failures;
  if (!o.json.empty()) {
    std::ofstream out(o.json);
    out << doc.dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "bench soak: %s: cannot write\n", o.json.c_str());
      return comocap::tool::kExitFailure;
    }
  }
  for (const std::string& f : failures) std::fprintf(stderr, "bench soak: FAILED: %s\n", f.c_str());
  return failures.empty() ? comocap::tool::kExitOk : comocap::tool::kExitFailure;
}

const comocap::tool::Register kBenchSoak(
    "bench", "soak", "a long live UDP run with garbage mixed in, then its replay: memory, loss, live = replay",
    [](CLI::App& app) {
      auto o = std::make_shared<SoakOptions>();
      app.add_option("--seconds", o->seconds, "length of the live run")->check(CLI::Range(1.0, 86400.0));
      app.add_option("--json", o->json, "write the figures here");
      app.add_option("--port", o->port, "UDP port on 127.0.0.1 (0: one the system chooses)")->check(CLI::Range(0, 65535));
      app.add_option("--garbage-every", o->garbage_every, "one datagram in this many is garbage (0: none)")
          ->check(CLI::Range(0, 1000000));
      app.add_option("--lose-every", o->lose_every,
                     "check of the loss detection: count every Nth valid datagram as sent without sending it")
          ->check(CLI::Range(0, 1000000));
      app.add_option("--max-slope", o->max_slope, "largest memory growth after warm-up accepted (MB/min)")
          ->check(CLI::Range(0.0, 1e6));
      app.add_option("--segment-seconds", o->segment_seconds, "start a new recording file this often")
          ->check(CLI::Range(1.0, 86400.0));
      app.add_option("--record-dir", o->record_dir, "keep the recording files here (default: a temporary folder, removed)");
      app.add_option("--seed", o->seed, "seed of the noise and of the garbage");
      return std::function<int()>([o] { return run_soak(*o); });
    });

}  // namespace
