// `comocap track`: tracks from a live UDP stream or a recording, optionally records what it
// applied, and writes the per-sender statistics at the end.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "core/rig.hpp"
#include "filter/tracker.hpp"
#include "io/crc32.hpp"
#include "filter/tracker_sink.hpp"
#include "io/recording.hpp"
#include "io/source.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

nlohmann::json stats_json(const comocap::io::SenderStats& s) {
  return {{"sender", s.sender},       {"received", s.received},   {"applied", s.applied},
          {"late", s.late},           {"duplicate", s.duplicate}, {"malformed", s.malformed},
          {"crc_failures", s.crc_failures}, {"queue_overflows", s.queue_overflows}, {"invalid", s.invalid}};
}

struct TrackOptions {
  std::string source, rig, record, stats_json;
  double duration = 0.0, window = 0.02, flush_period = 0.1;
  bool any_sender = false, realtime = false;
};

int run_track(const TrackOptions& o) {
  namespace io = comocap::io;
  io::SourceConfig sc;
  sc.ingest.reorder_window = o.window;
  sc.realtime = o.realtime;
  comocap::Rig rig;
  if (!o.rig.empty()) {
    const comocap::Status s = comocap::load_rig_json(o.rig, &rig);
    if (!s) {
      std::fprintf(stderr, "comocap track: %s\n", s.message().c_str());
      return comocap::tool::kExitBadInput;
    }
    if (!o.any_sender) {
      for (const auto& t : rig.transceivers()) sc.ingest.senders.push_back(t.id);
    }
  }
  std::unique_ptr<io::Source> source;
  comocap::Status s = io::Source::create(o.source, sc, &source);
  if (!s) {
    std::fprintf(stderr, "comocap track: %s\n", s.message().c_str());
    return s.code() == COMOCAP_ERROR_NETWORK ? comocap::tool::kExitFailure : comocap::tool::kExitBadInput;
  }
  if (o.rig.empty()) {
    if (!source->recording() || !source->recording()->has_rig) {
      std::fprintf(stderr, "comocap track: --rig is required for %s\n", o.source.c_str());
      return comocap::tool::kExitBadInput;
    }
    rig = source->recording()->rig;
  }
  std::unique_ptr<comocap::filter::Tracker> tracker;
  s = comocap::filter::Tracker::create(rig, comocap::filter::TrackerConfig(), &tracker);
  if (!s) {
    std::fprintf(stderr, "comocap track: %s\n", s.message().c_str());
    return comocap::tool::kExitBadInput;
  }
  std::unique_ptr<io::RecordingWriter> recorder;
  if (!o.record.empty()) {
    io::RecorderConfig rc;
    rc.flush_period = o.flush_period;
    s = io::RecordingWriter::create(o.record, rig, rc, &recorder);
    if (!s) {
      std::fprintf(stderr, "comocap track: %s\n", s.message().c_str());
      return comocap::tool::kExitBadInput;
    }
    source->ingest().set_observer(recorder.get());
  }
  if (source->recording() && source->recording()->skipped_bytes) {
    std::fprintf(stderr, "comocap track: %s: skipped %llu bytes in %llu stretch(es), first at offset %llu (%s)\n",
                 o.source.c_str(), static_cast<unsigned long long>(source->recording()->skipped_bytes),
                 static_cast<unsigned long long>(source->recording()->skipped_regions),
                 static_cast<unsigned long long>(source->recording()->first_skip_offset),
                 source->recording()->first_skip_reason.c_str());
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  comocap::filter::TrackerSink sink(tracker.get());
  const auto start = std::chrono::steady_clock::now();
  if (!source->is_file()) {
    std::fprintf(stderr, "comocap track: listening on %s (port %u)%s\n", o.source.c_str(), source->local_port(),
                 o.duration > 0 ? "" : ", Ctrl-C to stop");
  }
  while (!g_stop) {
    if (o.duration > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= o.duration) {
      break;
    }
    if (!source->is_file()) source->ingest().wait(0.005);
    if (source->drain(&sink, 0, nullptr) == COMOCAP_END_OF_STREAM) break;
  }
  source->finish(&sink);
  if (recorder) {
    recorder->flush();
    if (!recorder->error().is_ok()) std::fprintf(stderr, "comocap track: %s\n", recorder->error().message().c_str());
  }
  const io::IngestTotals t = source->ingest().totals();
  size_t initialised = 0;
  for (const auto& tr : rig.transceivers()) {
    comocap::filter::TransceiverEstimate e;
    if (!tr.is_environment() && tracker->estimate(tr.id, &e) && e.initialised) ++initialised;
  }
  std::printf("source %s: %llu datagrams, %llu records received, %llu applied, %llu late, %llu duplicate, "
              "%llu malformed, %llu unknown-sender, %llu overflow; %zu/%zu body transceivers tracked\n",
              o.source.c_str(), static_cast<unsigned long long>(t.datagrams),
              static_cast<unsigned long long>(t.all.received), static_cast<unsigned long long>(t.all.applied),
              static_cast<unsigned long long>(t.all.late), static_cast<unsigned long long>(t.all.duplicate),
              static_cast<unsigned long long>(t.all.malformed), static_cast<unsigned long long>(t.unknown_sender),
              static_cast<unsigned long long>(t.all.queue_overflows), initialised, rig.body_count());
  if (!o.stats_json.empty()) {
    nlohmann::json doc;
    doc["source"] = o.source;
    doc["totals"] = stats_json(t.all);
    doc["totals"]["datagrams"] = t.datagrams;
    doc["totals"]["unknown_sender"] = t.unknown_sender;
    doc["totals"]["reorder_overflows"] = t.reorder_overflows;
    doc["senders"] = nlohmann::json::array();
    for (const auto& ss : source->ingest().sender_stats()) {
      if (ss.received || ss.malformed) doc["senders"].push_back(stats_json(ss));
    }
    doc["tracker_time"] = tracker->time();
    // The same fingerprint `comocap replay` prints: equal values mean bit-identical estimates.
    uint32_t crc = io::crc32(tracker->state().data(), sizeof(double) * static_cast<size_t>(tracker->state().size()));
    // Over the covariance blocks the filter keeps (never a dense 6N x 6N copy of a large rig).
    tracker->for_each_covariance_block([&crc](Eigen::Index, const Eigen::MatrixXd& block) {
      crc = io::crc32(block.data(), sizeof(double) * static_cast<size_t>(block.size()), crc);
    });
    doc["state_crc32"] = crc;
    doc["body_transceivers_tracked"] = initialised;
    if (recorder) {
      doc["recording"] = {{"path", o.record}, {"chunks", recorder->chunks_written()},
                          {"records", recorder->records_written()}};
    }
    std::ofstream out(o.stats_json);
    if (!out) {
      std::fprintf(stderr, "comocap track: %s: cannot write\n", o.stats_json.c_str());
      return comocap::tool::kExitFailure;
    }
    out << doc.dump(2) << "\n";
  }
  return comocap::tool::kExitOk;
}

const comocap::tool::Register kTrack(
    "", "track", "track from a live UDP stream or a recording; optionally record; write statistics",
    [](CLI::App& app) {
      auto o = std::make_shared<TrackOptions>();
      app.add_option("--source", o->source, "udp://HOST:PORT or file://PATH")->required();
      app.add_option("--rig", o->rig, "rig JSON (optional for a recording, which carries its rig)");
      app.add_option("--record", o->record, "write the applied records to this recording file");
      app.add_option("--stats-json", o->stats_json, "write per-sender statistics here at the end");
      app.add_option("--duration", o->duration, "stop after this many seconds (0 = until end or Ctrl-C)")
          ->check(CLI::NonNegativeNumber);
      app.add_option("--window", o->window, "reorder window in seconds of timestamp time")
          ->check(CLI::Range(0.0, 60.0));
      app.add_option("--flush-period", o->flush_period, "recorder flush period (s)")->check(CLI::Range(0.0, 3600.0));
      app.add_flag("--any-sender", o->any_sender, "accept any sender id, not only the rig's transceiver ids");
      app.add_flag("--realtime", o->realtime, "file sources: replay at the pace of the timestamps");
      return std::function<int()>([o] { return run_track(*o); });
    });

}  // namespace
