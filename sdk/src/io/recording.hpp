// Recording files: the wire format's packets back to back, append-only.
//
//   chunk 0: the rig (JSON) so the file is self-contained
//   then, in the order they were applied: measurement chunks (one per flush period), truth chunks,
//   clock chunks. Each chunk carries its own CRC-32; the writer hands a chunk to the operating
//   system whole (one write call) when its period has passed, so a recorder killed at any moment
//   loses at most the chunk it had not yet written.
//
// The reader takes every chunk that checks out; after a torn or corrupt stretch it searches for
// the next magic that starts a valid chunk, and reports how many bytes it skipped and where.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "core/rig.hpp"
#include "core/status.hpp"
#include "io/ingest.hpp"
#include "io/wire.hpp"

namespace comocap::io {

inline constexpr uint32_t kRecorderSender = 0xFFFFFFFEu;  // the sender id of a recording's chunks

struct RecorderConfig {
  double flush_period = 0.1;        // s of wall-clock time between chunk writes (0 = every record)
  uint32_t max_chunk_records = 8192;  // a chunk is written when it holds this many records
  bool sync = false;                // fdatasync after each chunk (survives power loss, slower)
  Status validate() const;
};

class RecordingWriter final : public RecordSink {
 public:
  // Creates (truncates) the file and writes the rig chunk.
  static Status create(const std::string& path, const Rig& rig, const RecorderConfig& config,
                       std::unique_ptr<RecordingWriter>* out);
  ~RecordingWriter() override;  // writes what is pending

  // RecordSink: records as they are applied.
  comocap_result apply(const RangeMeasurement& m) override;
  comocap_result advance(double time) override;

  Status add_range(const RangeMeasurement& m);
  Status add_truth(const TruthRecord& t);
  Status add_clock(const ClockInfo& c);
  // Writes the pending chunk now.
  Status flush();
  const std::string& path() const { return path_; }
  uint64_t chunks_written() const { return chunks_written_; }
  uint64_t records_written() const { return records_written_; }  // ranges in written chunks
  const Status& error() const { return error_; }  // the first write error, if any

 private:
  RecordingWriter(std::string path, int fd, const RecorderConfig& config);
  Status write_packet(const std::vector<unsigned char>& bytes);
  Status maybe_flush();

  std::string path_;
  int fd_ = -1;
  RecorderConfig config_;
  uint32_t sequence_ = 0;
  std::vector<RangeMeasurement> ranges_;
  std::vector<TruthRecord> truth_;
  std::vector<unsigned char> buffer_;
  std::chrono::steady_clock::time_point last_flush_;
  uint64_t chunks_written_ = 0, records_written_ = 0;
  Status error_;
};

// A measurement chunk as read back: its sequence and records.
struct RecordedChunk {
  uint32_t sequence = 0;
  std::vector<RangeMeasurement> ranges;
};

struct Recording {
  std::string origin;            // the file name, for messages
  bool has_rig = false;
  Rig rig;
  std::string rig_json;
  std::vector<RecordedChunk> chunks;  // measurement chunks in file order
  std::vector<TruthRecord> truth;
  std::vector<ClockInfo> clocks;
  uint64_t bytes = 0;            // file size
  uint64_t skipped_bytes = 0;    // not part of any valid chunk
  uint64_t skipped_regions = 0;  // how many separate stretches were skipped
  uint64_t first_skip_offset = 0;
  std::string first_skip_reason;
  size_t range_count() const;
};

// Parses recording bytes. Fails (PARSE / FORMAT_MAGIC / ...) only when not even the first chunk is
// valid or the rig chunk does not parse; torn tails and corrupt stretches are skipped and reported.
Status parse_recording(const unsigned char* data, size_t size, const std::string& origin, Recording* out);
Status read_recording(const std::string& path, Recording* out);

}  // namespace comocap::io
