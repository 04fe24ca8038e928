// `comocap sim`: runs a simulated scenario (comocap_sim.h) and streams it live over UDP in the
// wire format (paced in real time), records it with its ground truth, or both.
//
// Datagrams: per cycle, one per measuring transceiver (sender = its id, sequence + 1 per datagram
// of that sender), split when a sender has more ranges than a datagram holds. The recording holds
// the rig, the ranges in timestamp order and the true positions at every cycle.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <thread>
#include <unordered_map>

#include "api/api_internal.hpp"
#include "command.hpp"
#include "comocap/comocap_sim.h"
#include "io/ingest.hpp"
#include "io/recording.hpp"
#include "io/udp.hpp"

namespace {

namespace io = comocap::io;

struct SimArgs {
  std::vector<std::string> mocap;
  std::string csv, layout = "room4", timing = "all-pairs", send, record, rig_out;
  double rate = 120.0, noise_mm = 2.0, duration = 0.0, window = 0.1;
  uint64_t seed = 1;
  bool no_pace = false;
};

int bad(const std::string& msg) {
  std::fprintf(stderr, "comocap sim: %s\n", msg.c_str());
  return comocap::tool::kExitBadInput;
}

// Hands the records the ordering releases to the recorder.
class RecorderSink final : public io::RecordSink {
 public:
  explicit RecorderSink(io::RecordingWriter* w) : writer_(w) {}
  comocap_result apply(const comocap::RangeMeasurement& m) override { return writer_->add_range(m).code(); }
  comocap_result advance(double) override { return COMOCAP_SUCCESS; }

 private:
  io::RecordingWriter* writer_;
};

int run_sim(const SimArgs& a) {
  if (a.send.empty() && a.record.empty() && a.rig_out.empty()) {
    return bad("nothing to do: give --send udp://HOST:PORT, --record FILE and/or --rig-out FILE");
  }
  if (!a.csv.empty() && !a.mocap.empty()) return bad("give either --mocap A.bvh B.bvh or --trajectories F.csv");
  comocap_sim_config o = COMOCAP_SIM_CONFIG_INIT;
  o.layout = a.layout.c_str();
  o.rate_hz = a.rate;
  o.noise_sigma = a.noise_mm / 1000.0;
  o.seed = a.seed;
  if (a.timing == "all-pairs") {
    o.timing = COMOCAP_SIM_TIMING_ALL_PAIRS;
  } else if (a.timing == "broadcast") {
    o.timing = COMOCAP_SIM_TIMING_BROADCAST;
  } else {
    return bad("--timing must be all-pairs or broadcast");
  }
  comocap_sim_scenario sc = nullptr;
  comocap_result r;
  if (!a.csv.empty()) {
    r = comocap_sim_scenario_create_csv(a.csv.c_str(), &o, &sc);
  } else {
    const std::string dir = COMOCAP_SOURCE_DIR "/samples/data/mocap/cmu/";
    const std::string pa = a.mocap.empty() ? dir + "18_01.bvh" : a.mocap[0];
    const std::string pb = a.mocap.empty() ? dir + "19_01.bvh" : a.mocap[1];
    r = comocap_sim_scenario_create_bvh(pa.c_str(), pb.c_str(), &o, &sc);
  }
  if (COMOCAP_FAILED(r)) return bad(comocap_thread_last_error());
  std::unique_ptr<comocap_sim_scenario_T, void (*)(comocap_sim_scenario)> guard_sc(sc, comocap_sim_scenario_destroy);
  comocap_rig rig_handle = nullptr;
  if (COMOCAP_FAILED(comocap_sim_scenario_create_rig(sc, &rig_handle))) return bad(comocap_sim_scenario_last_error(sc));
  const comocap::Rig rig = comocap::api::resolve<comocap::api::RigObject>(rig_handle)->rig;  // live: just made
  comocap_rig_destroy(rig_handle);
  comocap_sim_info info = COMOCAP_SIM_INFO_INIT;
  comocap_sim_scenario_get_info(sc, &info);

  if (!a.rig_out.empty()) {
    std::ofstream out(a.rig_out);
    if (!out) return bad(a.rig_out + ": cannot write");
    out << comocap::rig_to_json(rig) << "\n";
  }
  std::unique_ptr<io::UdpSender> sender;
  if (!a.send.empty()) {
    io::Endpoint to;
    comocap::Status s = io::parse_udp_url(a.send, &to);
    if (s) s = io::UdpSender::create(to, &sender);
    if (!s) return bad(s.message());
  }
  std::unique_ptr<io::RecordingWriter> writer;
  std::unique_ptr<io::Ingest> order;
  std::unique_ptr<RecorderSink> to_file;
  if (!a.record.empty()) {
    comocap::Status s = io::RecordingWriter::create(a.record, rig, io::RecorderConfig(), &writer);
    if (!s) return bad(s.message());
    // Broadcast timing stamps ranges at their arrival, not in cycle order: order them first.
    io::IngestConfig ic;
    ic.reorder_window = a.window;
    ic.mode = io::ApplyMode::Push;
    ic.queue_capacity = 1u << 20;
    ic.max_senders = 65536;
    s = io::Ingest::create(ic, &order);
    if (!s) return bad(s.message());
    to_file = std::make_unique<RecorderSink>(writer.get());
  }
  if (a.send.empty() && a.rig_out.size() && a.record.empty()) return comocap::tool::kExitOk;

  std::vector<comocap_range_measurement> ranges;
  std::vector<comocap_sim_truth> truth(info.body_transceivers);
  for (auto& t : truth) t = COMOCAP_SIM_TRUTH_INIT;
  std::vector<comocap::RangeMeasurement> group;
  std::vector<io::TruthRecord> truth_records;
  std::vector<unsigned char> bytes(io::kMaxDatagramBytes);
  std::unordered_map<uint32_t, uint32_t> sequence;
  uint64_t cycles = 0, datagrams = 0, records = 0;
  const auto start = std::chrono::steady_clock::now();
  double t0 = 0.0, t = 0.0;
  const bool pace = sender && !a.no_pace;
  while (comocap_sim_scenario_step(sc, &t) == COMOCAP_SUCCESS) {
    if (cycles == 0) t0 = t;
    if (a.duration > 0 && t - t0 >= a.duration) break;
    ++cycles;
    uint32_t n = 0;
    comocap_sim_scenario_get_ranges(sc, 0, &n, nullptr);
    if (ranges.size() < n) ranges.resize(n, COMOCAP_RANGE_MEASUREMENT_INIT);
    comocap_sim_scenario_get_ranges(sc, n, &n, ranges.data());
    std::stable_sort(ranges.begin(), ranges.begin() + n,
                     [](const auto& x, const auto& y) { return x.from_id < y.from_id; });
    if (pace) std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                        std::chrono::duration<double>(t - t0)));
    for (uint32_t i = 0; i < n;) {
      const uint32_t from = ranges[i].from_id;
      group.clear();
      while (i < n && ranges[i].from_id == from && group.size() < io::kMaxRecordsPerDatagram) {
        const auto& m = ranges[i++];
        group.push_back({m.time, m.from_id, m.to_id, m.range, m.sigma, m.flags});
      }
      const uint32_t seq = ++sequence[from];
      if (sender) {
        const size_t len = io::encode_ranges_into(from, seq, group.data(), group.size(), bytes.data(), bytes.size());
        if (!sender->send(bytes.data(), len)) {
          std::fprintf(stderr, "comocap sim: %s: %s\n", a.send.c_str(), sender->last_error().c_str());
          return comocap::tool::kExitFailure;
        }
        ++datagrams;
      }
      if (order) order->offer_records(from, seq, group.data(), group.size());
      records += group.size();
    }
    if (writer) {
      order->drain(to_file.get());
      uint32_t tn = static_cast<uint32_t>(truth.size());
      comocap_sim_scenario_get_truth(sc, tn, &tn, truth.data());
      truth_records.clear();
      for (uint32_t k = 0; k < tn; ++k) {
        truth_records.push_back({t, truth[k].transceiver_id,
                                 comocap::Vec3(truth[k].position[0], truth[k].position[1], truth[k].position[2])});
      }
      for (const auto& tr : truth_records) writer->add_truth(tr);
      if (!writer->error().is_ok()) {
        std::fprintf(stderr, "comocap sim: %s\n", writer->error().message().c_str());
        return comocap::tool::kExitFailure;
      }
    }
  }
  if (writer) {
    order->flush(to_file.get());
    writer->flush();
    if (!writer->error().is_ok()) {
      std::fprintf(stderr, "comocap sim: %s\n", writer->error().message().c_str());
      return comocap::tool::kExitFailure;
    }
  }
  std::printf("sim: %u users, %u body + %u environment transceivers, %llu cycles at %.0f Hz, %llu ranges%s%s\n",
              info.users, info.body_transceivers, info.environment_transceivers,
              static_cast<unsigned long long>(cycles), info.rate_hz, static_cast<unsigned long long>(records),
              sender ? (", " + std::to_string(datagrams) + " datagrams to " + a.send).c_str() : "",
              writer ? (", recorded to " + a.record).c_str() : "");
  return comocap::tool::kExitOk;
}

const comocap::tool::Register kSim(
    "", "sim", "run a simulated scenario: stream it over UDP (real time) and/or record it with truth",
    [](CLI::App& app) {
      auto a = std::make_shared<SimArgs>();
      app.add_option("--mocap", a->mocap, "two BVH files (default: the CMU pair in samples/data)")->expected(2);
      app.add_option("--trajectories", a->csv, "a CSV of trajectories instead (docs/simulator.md)");
      app.add_option("--layout", a->layout, "environment layout: paper2, room4, room8 or a JSON file");
      app.add_option("--rate", a->rate, "cycles per second")->check(CLI::Range(1.0, 1000.0));
      app.add_option("--noise-mm", a->noise_mm, "range noise (mm)")->check(CLI::NonNegativeNumber);
      app.add_option("--seed", a->seed, "noise seed");
      app.add_option("--timing", a->timing, "all-pairs or broadcast");
      app.add_option("--duration", a->duration, "stop after this many seconds of motion (0 = all)")
          ->check(CLI::NonNegativeNumber);
      app.add_option("--send", a->send, "stream to udp://HOST:PORT, paced in real time");
      app.add_option("--record", a->record, "write a recording with the ground truth");
      app.add_option("--rig-out", a->rig_out, "write the scenario's rig as JSON (for comocap track --rig)");
      app.add_option("--window", a->window, "ordering window for the recording (s)")->check(CLI::Range(0.0, 60.0));
      app.add_flag("--no-pace", a->no_pace, "send as fast as possible instead of in real time");
      return std::function<int()>([a] { return run_sim(*a); });
    });

}  // namespace
