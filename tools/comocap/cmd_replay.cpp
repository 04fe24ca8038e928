// `comocap replay`: runs a recording through the tracker (stepped, so the same file gives the same
// estimates bit for bit) and writes a summary, with the error against truth where the file holds it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <chrono>
#include <map>
#include <thread>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "filter/tracker.hpp"
#include "io/crc32.hpp"
#include "filter/tracker_sink.hpp"
#include "io/source.hpp"

namespace {

namespace io = comocap::io;
namespace filter = comocap::filter;

// Applies to the tracker, and after each step compares the estimates with the truth of that time.
class TruthCheckingSink final : public io::RecordSink {
 public:
  TruthCheckingSink(comocap::filter::Tracker* t, const std::vector<io::TruthRecord>& truth) : sink_(t), tracker_(t) {
    for (const auto& r : truth) truth_[r.time].push_back(r);
  }
  comocap_result apply(const comocap::RangeMeasurement& m) override { return sink_.apply(m); }
  comocap_result advance(double time) override {
    const comocap_result r = sink_.advance(time);
    ++steps_;
    auto it = truth_.find(time);
    if (it == truth_.end()) return r;
    for (const auto& tr : it->second) {
      comocap::filter::TransceiverEstimate e;
      if (tracker_->estimate(tr.transceiver, &e) && e.initialised) {
        errors_.push_back((e.position - tr.position).norm());
      } else {
        ++missing_;
      }
    }
    return r;
  }
  std::vector<double> errors_;
  uint64_t missing_ = 0, steps_ = 0;

 private:
  filter::TrackerSink sink_;
  comocap::filter::Tracker* tracker_;
  std::map<double, std::vector<io::TruthRecord>> truth_;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

int run_replay(const std::string& path, const std::string& json_path, bool realtime) {
  io::SourceConfig sc;
  sc.realtime = realtime;
  std::unique_ptr<io::Source> source;
  comocap::Status s = io::Source::create("file://" + path, sc, &source);
  if (!s) {
    std::fprintf(stderr, "comocap replay: %s\n", s.message().c_str());
    return comocap::tool::kExitBadInput;
  }
  const io::Recording& rec = *source->recording();
  std::unique_ptr<comocap::filter::Tracker> tracker;
  s = comocap::filter::Tracker::create(rec.rig, comocap::filter::TrackerConfig(), &tracker);
  if (!s) {
    std::fprintf(stderr, "comocap replay: %s: %s\n", path.c_str(), s.message().c_str());
    return comocap::tool::kExitBadInput;
  }
  if (rec.skipped_bytes) {
    std::fprintf(stderr, "comocap replay: %s: skipped %llu bytes (first at offset %llu: %s)\n", path.c_str(),
                 static_cast<unsigned long long>(rec.skipped_bytes),
                 static_cast<unsigned long long>(rec.first_skip_offset), rec.first_skip_reason.c_str());
  }
  TruthCheckingSink sink(tracker.get(), rec.truth);
  const auto start = std::chrono::steady_clock::now();
  while (source->drain(&sink, 0, nullptr) != COMOCAP_END_OF_STREAM) {
    if (realtime) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const io::IngestTotals t = source->ingest().totals();
  // A fingerprint of the final estimate: equal fingerprints mean bit-identical replays.
  uint32_t crc = io::crc32(tracker->state().data(), sizeof(double) * static_cast<size_t>(tracker->state().size()));
  // Over the covariance blocks the filter keeps (never a dense 6N x 6N copy of a large rig).
  tracker->for_each_covariance_block([&crc](Eigen::Index, const Eigen::MatrixXd& block) {
    crc = io::crc32(block.data(), sizeof(double) * static_cast<size_t>(block.size()), crc);
  });
  nlohmann::json doc;
  doc["recording"] = path;
  doc["bytes"] = rec.bytes;
  doc["skipped_bytes"] = rec.skipped_bytes;
  doc["chunks"] = rec.chunks.size();
  doc["records"] = rec.range_count();
  doc["applied"] = t.all.applied;
  doc["late"] = t.all.late;
  doc["invalid"] = t.all.invalid;
  doc["steps"] = sink.steps_;
  doc["tracker_time"] = tracker->time();
  doc["wall_seconds"] = wall;
  doc["state_crc32"] = crc;
  doc["estimates"] = nlohmann::json::array();
  for (const auto& tr : rec.rig.transceivers()) {
    if (tr.is_environment()) continue;
    comocap::filter::TransceiverEstimate e;
    if (!tracker->estimate(tr.id, &e)) continue;
    nlohmann::json je{{"id", tr.id}, {"user", tr.user}, {"initialised", e.initialised}};
    if (e.initialised) {
      je["position"] = {e.position.x(), e.position.y(), e.position.z()};
      je["sigma"] = std::sqrt(std::max(0.0, e.covariance.trace() / 3.0));
    }
    doc["estimates"].push_back(je);
  }
  if (!rec.truth.empty()) {
    double sq = 0;
    for (double e : sink.errors_) sq += e * e;
    doc["truth"] = {{"samples", sink.errors_.size()},
                    {"missing", sink.missing_},
                    {"rms_m", sink.errors_.empty() ? NAN : std::sqrt(sq / static_cast<double>(sink.errors_.size()))},
                    {"p50_m", percentile(sink.errors_, 0.5)},
                    {"p95_m", percentile(sink.errors_, 0.95)},
                    {"max_m", sink.errors_.empty() ? NAN : *std::max_element(sink.errors_.begin(), sink.errors_.end())}};
  }
  std::ofstream out(json_path);
  if (!out) {
    std::fprintf(stderr, "comocap replay: %s: cannot write\n", json_path.c_str());
    return comocap::tool::kExitFailure;
  }
  out << doc.dump(2) << "\n";
  std::printf("replayed %s: %llu records in %zu chunks, %llu steps, %.3f s wall, state crc32 %08x%s\n", path.c_str(),
              static_cast<unsigned long long>(t.all.applied), rec.chunks.size(),
              static_cast<unsigned long long>(sink.steps_), wall, crc,
              rec.truth.empty() ? ", no truth in the file" : "");
  return comocap::tool::kExitOk;
}

const comocap::tool::Register kReplay("", "replay", "replay a recording through the tracker and summarise",
                                      [](CLI::App& app) {
                                        auto path = std::make_shared<std::string>();
                                        auto json = std::make_shared<std::string>();
                                        auto realtime = std::make_shared<bool>(false);
                                        app.add_option("recording", *path, "recording file")->required();
                                        app.add_option("--json", *json, "summary JSON output")->required();
                                        app.add_flag("--realtime", *realtime, "pace by the timestamps");
                                        return std::function<int()>(
                                            [=] { return run_replay(*path, *json, *realtime); });
                                      });

}  // namespace
