// `comocap bench io`: the I/O path's speed.
//  1. decode + validate + queue on one core (records/s), against a CRC-32-only pass over the same
//     bytes as the baseline measured in the same run;
//  2. UDP loopback ingest of 8 users x 13 transceivers at 120 Hz (one datagram per transceiver
//     per frame): latency from the kernel's arrival timestamp (SO_TIMESTAMPNS) to the record being
//     handed to the filter, and loss. Loopback only, bounded in time.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <thread>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "filter/tracker.hpp"
#include "io/crc32.hpp"
#include "io/ingest.hpp"
#include "io/udp.hpp"
#include "lab/synthetic.hpp"

namespace {

namespace io = comocap::io;
using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

double percentile(std::vector<int64_t>& v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return static_cast<double>(v[k]);
}

// The latency distribution at 1000 quantiles (us), for the plot.
std::vector<double> quantiles_us(std::vector<int64_t> v) {
  std::vector<double> q;
  if (v.empty()) return q;
  std::sort(v.begin(), v.end());
  for (int i = 0; i < 1000; ++i) {
    const size_t k = std::min(v.size() - 1, static_cast<size_t>((i + 0.5) / 1000.0 * static_cast<double>(v.size())));
    q.push_back(static_cast<double>(v[k]) / 1000.0);
  }
  return q;
}

// Validates each record as the filter would (Tracker::check_range) and counts it. The filter's
// update cost is the filter's benchmark; this one measures the path up to the filter.
class ValidatingSink final : public io::RecordSink {
 public:
  explicit ValidatingSink(const comocap::filter::Tracker* t) : tracker_(t) {}
  comocap_result apply(const comocap::RangeMeasurement& m) override {
    const comocap::Status s = tracker_->check_range(m);
    if (!s) return s.code();
    ++applied;
    return COMOCAP_SUCCESS;
  }
  comocap_result advance(double) override { return COMOCAP_SUCCESS; }
  uint64_t applied = 0;

 private:
  const comocap::filter::Tracker* tracker_;
};

struct Scene {
  io::SyntheticSession session;
  std::unique_ptr<comocap::filter::Tracker> tracker;
  explicit Scene(const io::SyntheticConfig& c) : session(c) {
    comocap::filter::TrackerConfig tc;
    tc.time_tolerance = 1e9;  // the benchmark validates records without advancing
    comocap::filter::Tracker::create(session.rig(), tc, &tracker);
  }
};

// Datagrams of `frames` frames, one per transceiver per frame.
std::vector<std::vector<unsigned char>> make_datagrams(const io::SyntheticSession& s, int frames, size_t* records) {
  std::vector<std::vector<unsigned char>> out;
  std::vector<comocap::RangeMeasurement> r;
  *records = 0;
  for (int f = 1; f <= frames; ++f) {
    for (size_t i = 0; i < s.body_ids().size(); ++i) {
      r.clear();
      s.sender_ranges(f, i, &r);
      out.emplace_back();
      io::encode_ranges(s.body_ids()[i], static_cast<uint32_t>(f), r.data(), r.size(), &out.back());
      *records += r.size();
    }
  }
  return out;
}

struct DecodeResult {
  double records_per_s = 0, crc_records_per_s = 0;
};

DecodeResult bench_decode(const Scene& scene, const std::vector<std::vector<unsigned char>>& datagrams,
                          size_t records) {
  io::IngestConfig ic;
  ic.mode = io::ApplyMode::Push;
  ic.queue_capacity = static_cast<uint32_t>(records + 16);
  ic.senders = scene.session.body_ids();
  std::unique_ptr<io::Ingest> in;
  io::Ingest::create(ic, &in);
  ValidatingSink sink(scene.tracker.get());
  // Timed: decode + validate + queue of every datagram; the queue holds them all, so draining
  // (the engine's side) happens outside the timed region.
  const auto t0 = Clock::now();
  for (const auto& d : datagrams) in->offer_datagram(d.data(), d.size());
  const double decode_s = std::chrono::duration<double>(Clock::now() - t0).count();
  in->drain(&sink);
  if (in->totals().all.received != records || in->totals().all.malformed != 0) {
    std::fprintf(stderr, "bench io: decode run lost records\n");
  }
  uint32_t sum = 0;
  const auto t1 = Clock::now();
  for (const auto& d : datagrams) sum ^= io::crc32(d.data(), d.size());
  const double crc_s = std::chrono::duration<double>(Clock::now() - t1).count();
  if (sum == 0x12345678u) std::fprintf(stderr, " ");  // keeps the baseline loop from being elided
  return {static_cast<double>(records) / decode_s, static_cast<double>(records) / crc_s};
}

// One encoded frame per entry: each transceiver's datagram, back to back.
struct Frames {
  std::vector<std::vector<unsigned char>> bytes;
  std::vector<uint64_t> records;
  size_t slots = 0;
};

// The datagrams are encoded before the run, so the sender (not what is measured) uses little CPU.
Frames prepare_frames(const Scene& scene, int frames) {
  Frames fr;
  fr.bytes.resize(static_cast<size_t>(frames));
  fr.records.assign(static_cast<size_t>(frames), 0);
  fr.slots = scene.session.body_ids().size();
  std::vector<comocap::RangeMeasurement> r;
  for (int f = 1; f <= frames; ++f) {
    for (size_t i = 0; i < fr.slots; ++i) {
      r.clear();
      scene.session.sender_ranges(f, i, &r);
      io::encode_ranges(scene.session.body_ids()[i], static_cast<uint32_t>(f), r.data(), r.size(),
                        &fr.bytes[static_cast<size_t>(f - 1)]);
      fr.records[static_cast<size_t>(f - 1)] += r.size();
    }
  }
  return fr;
}

// Sends every frame at `rate`. Burst: a frame's datagrams all at its start; otherwise each
// transceiver in its own time slot of the frame, as time-division transceiver networks transmit.
// Returns the records sent.
uint64_t send_frames(const Frames& fr, io::UdpSender* tx, double rate, bool burst) {
  uint64_t sent = 0;
  const auto start = Clock::now();
  for (size_t f = 0; f < fr.bytes.size(); ++f) {
    const auto& bytes = fr.bytes[f];
    size_t at = 0;
    bool ok = true;
    for (size_t slot = 0; at < bytes.size(); ++slot) {
      const double when = (static_cast<double>(f + 1) + (burst ? 0.0 : static_cast<double>(slot) / fr.slots)) / rate;
      std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(when)));
      uint32_t payload;
      std::memcpy(&payload, bytes.data() + at + 20, 4);
      const size_t n = io::kPacketOverhead + payload;
      ok = tx->send(bytes.data() + at, n) && ok;
      at += n;
    }
    if (ok) sent += fr.records[f];
  }
  return sent;
}

// The same traffic into a bare blocking socket that only reads the kernel timestamp: what this
// machine's scheduling and loopback cost at best, the baseline for the ingest's latency.
double baseline_p99_us(const Scene& scene, double seconds, bool burst, double* p50_us, std::vector<double>* q) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  const int on = 1, big = 8 << 20;
  ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &big, sizeof big) != 0) {
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);  // as UdpReceiver does
  }
  timeval tv{0, 100000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    ::close(fd);
    return 0.0;
  }
  std::unique_ptr<io::UdpSender> tx;
  if (!io::UdpSender::create({"127.0.0.1", ntohs(addr.sin_port)}, &tx).is_ok()) {
    ::close(fd);
    return 0.0;
  }
  const int frames = static_cast<int>(seconds * 120.0);
  const Frames fr = prepare_frames(scene, frames);
  std::vector<int64_t> latency;
  latency.reserve(static_cast<size_t>(frames) * fr.slots + 16);
  std::atomic<bool> done{false};
  std::thread rx([&] {
    std::vector<unsigned char> buf(65536);
    alignas(cmsghdr) unsigned char control[256];
    while (true) {
      iovec iov{buf.data(), buf.size()};
      msghdr m{};
      m.msg_iov = &iov;
      m.msg_iovlen = 1;
      m.msg_control = control;
      m.msg_controllen = sizeof control;
      const ssize_t n = ::recvmsg(fd, &m, 0);
      if (n < 0) {
        if (done) break;
        continue;
      }
      const int64_t now = io::realtime_ns();
      for (cmsghdr* c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
          timespec ts;
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          if (latency.size() < latency.capacity()) {
            latency.push_back(now - (static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec));
          }
        }
      }
    }
  });
  send_frames(fr, tx.get(), 120.0, burst);
  done = true;
  rx.join();
  ::close(fd);
  *p50_us = percentile(latency, 0.50) / 1000.0;
  *q = quantiles_us(latency);
  return percentile(latency, 0.99) / 1000.0;
}

struct UdpResult {
  double records_per_s = 0, p50_us = 0, p99_us = 0, max_us = 0;
  uint64_t sent = 0, applied = 0, lost = 0, kernel_drops = 0, datagrams = 0;
  int receive_buffer = 0;
  uint64_t queue_overflows = 0;
  std::vector<double> quantiles;
};

UdpResult bench_udp(const Scene& scene, double seconds, bool burst) {
  UdpResult res;
  io::IngestConfig ic;
  ic.mode = io::ApplyMode::Push;  // lowest latency: the engine advances on its own frame clock
  ic.reorder_window = 0.0;
  ic.senders = scene.session.body_ids();
  ic.queue_capacity = 1u << 18;
  std::unique_ptr<io::Ingest> in;
  io::Ingest::create(ic, &in);
  std::unique_ptr<io::UdpReceiver> rx;
  comocap::Status s = io::UdpReceiver::create({"127.0.0.1", 0}, in.get(), &rx);
  if (!s) {
    std::fprintf(stderr, "bench io: %s\n", s.message().c_str());
    return res;
  }
  std::unique_ptr<io::UdpSender> tx;
  s = io::UdpSender::create({"127.0.0.1", rx->local_port()}, &tx);
  if (!s) {
    std::fprintf(stderr, "bench io: %s\n", s.message().c_str());
    return res;
  }
  const double rate = 120.0;
  const int frames = static_cast<int>(seconds * rate);
  std::vector<int64_t> latency;
  latency.reserve(static_cast<size_t>(frames) * scene.session.ranges_per_frame() + 16);
  in->set_latency_log(&latency);
  std::atomic<bool> done{false};
  std::atomic<uint64_t> sent_records{0};
  const Frames fr = prepare_frames(scene, frames);
  std::thread sender([&] {
    sent_records = send_frames(fr, tx.get(), rate, burst);
    done = true;
  });
  ValidatingSink sink(scene.tracker.get());
  const auto t0 = Clock::now();
  // The engine side: wake on data, drain, repeat.
  Clock::time_point settle{};
  while (true) {
    in->wait(0.001);
    in->drain(&sink);
    if (done && settle == Clock::time_point{}) settle = Clock::now();
    if (done && sink.applied >= sent_records) break;
    if (done && Clock::now() - settle > std::chrono::seconds(3)) break;  // the rest is lost
  }
  sender.join();
  in->flush(&sink);
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  res.sent = sent_records;
  res.applied = sink.applied;
  res.lost = res.sent > res.applied ? res.sent - res.applied : 0;
  res.records_per_s = static_cast<double>(res.applied) / elapsed;
  res.kernel_drops = rx->kernel_drops();
  res.receive_buffer = rx->receive_buffer_bytes();
  res.datagrams = in->totals().datagrams;
  res.queue_overflows = in->totals().all.queue_overflows;
  res.quantiles = quantiles_us(latency);
  res.p50_us = percentile(latency, 0.50) / 1000.0;
  res.p99_us = percentile(latency, 0.99) / 1000.0;
  res.max_us = latency.empty() ? 0.0 : static_cast<double>(*std::max_element(latency.begin(), latency.end())) / 1000.0;
  return res;
}

// The latency distributions of the last run, ingest and bare socket, as a gnuplot PNG.
void plot_latency(const std::string& png, const std::vector<double>& ingest, const std::vector<double>& base) {
  const std::string dat = png + ".dat", gp = png + ".gp";
  {
    std::ofstream d(dat);
    d << "# quantile ingest_us baseline_us\n";
    for (size_t i = 0; i < ingest.size() && i < base.size(); ++i) {
      d << (i + 0.5) / 1000.0 << " " << std::max(ingest[i], 0.1) << " " << std::max(base[i], 0.1) << "\n";
    }
  }
  std::ofstream g(gp);
  g << "set terminal pngcairo size 800,480 font 'sans,10'\nset output '" << png << "'\n"
    << "set logscale x\nset xlabel 'latency, kernel arrival to record handed to the filter (us)'\n"
    << "set ylabel 'fraction of records'\nset key bottom right\nset grid\n"
    << "set title 'UDP loopback, 8 users x 13 transceivers at 120 Hz (last run)'\n"
    << "set arrow from 1000, graph 0 to 1000, graph 1 nohead dt 2 lc rgb 'red'\n"
    << "plot '" << dat << "' using 2:1 with lines lw 2 title 'comocap ingest', '" << dat
    << "' using 3:1 with lines lw 2 title 'bare blocking socket (baseline)'\n";
  g.close();
  if (std::system(("gnuplot '" + gp + "'").c_str()) != 0) std::fprintf(stderr, "bench io: gnuplot failed on %s\n", gp.c_str());
}

int run_bench_io(const std::string& json_path, int runs, double udp_seconds, bool burst, const std::string& png) {
  io::SyntheticConfig c;
  c.users = 8;
  c.per_user = 13;
  c.anchors = 4;
  c.rate = 120.0;
  const Scene scene(c);
  size_t records = 0;
  const auto datagrams = make_datagrams(scene.session, 120, &records);
  std::printf("bench io: 8 users x 13 transceivers, 4 anchors, every pair ranged: %zu records/frame, %zu datagrams/frame\n",
              scene.session.ranges_per_frame(), scene.session.body_ids().size());
  std::vector<double> dec, crc;
  for (int r = 0; r < runs; ++r) {
    const DecodeResult d = bench_decode(scene, datagrams, records);
    dec.push_back(d.records_per_s);
    crc.push_back(d.crc_records_per_s);
    std::printf("  decode run %d: %.2f M records/s (CRC-32 alone: %.2f M records/s)\n", r + 1, d.records_per_s / 1e6,
                d.crc_records_per_s / 1e6);
  }
  std::vector<double> rps, p50, p99, mx, b50, b99, base_q, ingest_q;
  uint64_t lost = 0, drops = 0, sent = 0, overflows = 0;
  for (int r = 0; r < runs; ++r) {
    const UdpResult u = bench_udp(scene, udp_seconds, burst);
    rps.push_back(u.records_per_s);
    p50.push_back(u.p50_us);
    p99.push_back(u.p99_us);
    mx.push_back(u.max_us);
    lost += u.lost;
    drops += u.kernel_drops;
    sent += u.sent;
    double base50 = 0;
    const double base99 = baseline_p99_us(scene, udp_seconds, burst, &base50, &base_q);
    b50.push_back(base50);
    b99.push_back(base99);
    std::printf("  baseline run %d (bare blocking socket, same traffic): p50 %.1f us, p99 %.1f us\n", r + 1, base50,
                base99);
    std::printf("  udp run %d: %llu records sent, %llu applied, %llu lost, %.0f records/s, latency p50 %.1f us, "
                "p99 %.1f us, max %.1f us, %llu datagrams dropped by the kernel (receive buffer %d bytes), "
                "%llu records dropped by a full queue\n",
                r + 1, static_cast<unsigned long long>(u.sent), static_cast<unsigned long long>(u.applied),
                static_cast<unsigned long long>(u.lost), u.records_per_s, u.p50_us, u.p99_us, u.max_us,
                static_cast<unsigned long long>(u.kernel_drops), u.receive_buffer,
                static_cast<unsigned long long>(u.queue_overflows));
    overflows += u.queue_overflows;
    ingest_q = u.quantiles;
  }
  nlohmann::json doc;
  doc["decode_records_per_s"] = median(dec);
  doc["decode_baseline_crc32_records_per_s"] = median(crc);
  doc["decode_vs_crc32_ratio"] = median(dec) / median(crc);
  doc["udp_records_per_s"] = median(rps);
  doc["udp_latency_p50_us"] = median(p50);
  doc["udp_latency_p99_us"] = median(p99);
  doc["udp_latency_max_us"] = median(mx);
  doc["udp_lost"] = lost;
  doc["udp_baseline_latency_p50_us"] = median(b50);
  doc["udp_baseline_latency_p99_us"] = median(b99);
  doc["udp_latency_p99_vs_baseline_ratio"] = median(b99) > 0 ? median(p99) / median(b99) : 0.0;
  doc["udp_sent"] = sent;
  doc["udp_kernel_drops"] = drops;
  doc["udp_queue_overflows"] = overflows;
  doc["runs"] = runs;
  {
    std::ifstream la("/proc/loadavg");
    double one = 0;
    if (la >> one) doc["loadavg_1min_at_end"] = one;  // other work on the machine shows in the tail
  }
  doc["udp_seconds_per_run"] = udp_seconds;
  doc["udp_sending"] = burst ? "burst: all 104 datagrams of a frame at its start" : "slotted: 104 datagrams spread over each frame";
  doc["scene"] = {{"users", 8}, {"transceivers_per_user", 13}, {"anchors", 4}, {"rate_hz", 120},
                  {"records_per_frame", scene.session.ranges_per_frame()}};
  doc["decode_runs_records_per_s"] = dec;
  doc["udp_runs_latency_p99_us"] = p99;
  doc["targets"] = {{"decode_records_per_s", 5e6}, {"udp_latency_p99_us", 1000}, {"udp_lost", 0}};
  std::printf("median of %d: decode %.2f M records/s (%.2fx the CRC-only pass), udp %.0f records/s, p50 %.1f us, p99 %.1f us, lost %llu\n",
              runs, median(dec) / 1e6, median(dec) / median(crc), median(rps), median(p50), median(p99),
              static_cast<unsigned long long>(lost));
  if (!png.empty()) plot_latency(png, ingest_q, base_q);
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    if (!out) {
      std::fprintf(stderr, "bench io: %s: cannot write\n", json_path.c_str());
      return comocap::tool::kExitFailure;
    }
    out << doc.dump(2) << "\n";
  }
  return comocap::tool::kExitOk;
}

const comocap::tool::Register kBenchIo("bench", "io", "I/O speed: decode throughput, UDP loopback latency and loss",
                                       [](CLI::App& app) {
                                         auto json = std::make_shared<std::string>();
                                         auto runs = std::make_shared<int>(5);
                                         auto secs = std::make_shared<double>(2.0);
                                         auto burst = std::make_shared<bool>(false);
                                         auto png = std::make_shared<std::string>();
                                         app.add_option("--plot", *png, "draw the latency distributions (gnuplot PNG)");
                                         app.add_flag("--burst", *burst,
                                                      "send each frame's 104 datagrams at once, not in time slots");
                                         app.add_option("--json", *json, "write the figures here");
                                         app.add_option("--runs", *runs, "runs of each part (median reported)")
                                             ->check(CLI::Range(1, 20));
                                         app.add_option("--udp-seconds", *secs, "length of each UDP run")
                                             ->check(CLI::Range(0.5, 30.0));
                                         return std::function<int()>([=] { return run_bench_io(*json, *runs, *secs, *burst, *png); });
                                       });

}  // namespace
