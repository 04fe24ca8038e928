#include "io/recording.hpp"

#include "core/limits.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace comocap::io {

Status RecorderConfig::validate() const {
  if (!std::isfinite(flush_period) || flush_period < 0.0 || flush_period > 3600.0) {
    return {COMOCAP_ERROR_CONFIG_INVALID, "recorder flush period must be in [0, 3600] s"};
  }
  const size_t max_records = (kMaxChunkBytes - kPacketOverhead) / kRangeRecordBytes;
  if (max_chunk_records < 1 || max_chunk_records > max_records) {
    return {COMOCAP_ERROR_CONFIG_INVALID,
            "recorder chunk size must be in [1, " + std::to_string(max_records) + "] records"};
  }
  return Status::ok();
}

RecordingWriter::RecordingWriter(std::string path, int fd, const RecorderConfig& config)
    : path_(std::move(path)), fd_(fd), config_(config), last_flush_(std::chrono::steady_clock::now()) {
  ranges_.reserve(config.max_chunk_records);
  truth_.reserve(config.max_chunk_records);
  buffer_.reserve(kPacketOverhead + config.max_chunk_records * kRangeRecordBytes);
}

RecordingWriter::~RecordingWriter() {
  flush();
  if (fd_ >= 0) ::close(fd_);
}

Status RecordingWriter::create(const std::string& path, const Rig& rig, const RecorderConfig& config,
                               std::unique_ptr<RecordingWriter>* out) {
  COMOCAP_RETURN_IF_ERROR(config.validate());
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return {COMOCAP_ERROR_FILE_IO, path + ": cannot create: " + std::strerror(errno)};
  std::unique_ptr<RecordingWriter> w(new RecordingWriter(path, fd, config));
  std::vector<unsigned char> bytes;
  encode_rig(kRecorderSender, w->sequence_++, rig_to_json(rig), &bytes);
  COMOCAP_RETURN_IF_ERROR(w->write_packet(bytes));
  *out = std::move(w);
  return Status::ok();
}

Status RecordingWriter::write_packet(const std::vector<unsigned char>& bytes) {
  if (!error_.is_ok()) return error_;
  // One write per chunk (O_APPEND): the chunk reaches the file whole or, on a crash mid-write,
  // as a torn tail the reader detects by its length and CRC.
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      error_ = Status(COMOCAP_ERROR_FILE_IO, path_ + ": write failed: " + std::strerror(errno));
      return error_;
    }
    done += static_cast<size_t>(n);
  }
  if (config_.sync && ::fdatasync(fd_) != 0) {
    error_ = Status(COMOCAP_ERROR_FILE_IO, path_ + ": fdatasync failed: " + std::strerror(errno));
    return error_;
  }
  ++chunks_written_;
  return Status::ok();
}

Status RecordingWriter::flush() {
  if (!error_.is_ok()) return error_;
  last_flush_ = std::chrono::steady_clock::now();
  if (!ranges_.empty()) {
    buffer_.clear();
    encode_ranges(kRecorderSender, sequence_++, ranges_.data(), ranges_.size(), &buffer_);
    COMOCAP_RETURN_IF_ERROR(write_packet(buffer_));
    records_written_ += ranges_.size();
    ranges_.clear();
  }
  if (!truth_.empty()) {
    buffer_.clear();
    encode_truth(kRecorderSender, sequence_++, truth_.data(), truth_.size(), &buffer_);
    COMOCAP_RETURN_IF_ERROR(write_packet(buffer_));
    truth_.clear();
  }
  return Status::ok();
}

Status RecordingWriter::maybe_flush() {
  if (ranges_.size() >= config_.max_chunk_records || truth_.size() >= config_.max_chunk_records) {
    return flush();
  }
  const double since = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_flush_).count();
  if (since >= config_.flush_period) return flush();
  return Status::ok();
}

Status RecordingWriter::add_range(const RangeMeasurement& m) {
  if (!error_.is_ok()) return error_;
  ranges_.push_back(m);
  return maybe_flush();
}

Status RecordingWriter::add_truth(const TruthRecord& t) {
  if (!error_.is_ok()) return error_;
  truth_.push_back(t);
  return maybe_flush();
}

Status RecordingWriter::add_clock(const ClockInfo& c) {
  COMOCAP_RETURN_IF_ERROR(flush());
  buffer_.clear();
  encode_clock(kRecorderSender, sequence_++, c, &buffer_);
  return write_packet(buffer_);
}

comocap_result RecordingWriter::apply(const RangeMeasurement& m) { return add_range(m).code(); }
comocap_result RecordingWriter::advance(double) { return maybe_flush().code(); }

size_t Recording::range_count() const {
  size_t n = 0;
  for (const auto& c : chunks) n += c.ranges.size();
  return n;
}

Status parse_recording(const unsigned char* data, size_t size, const std::string& origin, Recording* out) {
  Recording rec;
  rec.origin = origin;
  rec.bytes = size;
  size_t at = 0;
  bool first = true;
  bool in_skip = false;
  while (at < size) {
    PacketView view;
    std::string detail;
    const DecodeError e = decode_packet(data + at, size - at, kMaxChunkBytes, false, &view, &detail);
    if (e != DecodeError::None) {
      if (first) {
        return {decode_error_code(e), origin + ": offset 0: not a readable recording (" +
                                          std::string(decode_error_name(e)) + ": " + detail + ")"};
      }
      if (!in_skip) {
        if (rec.skipped_regions == 0) {
          rec.first_skip_offset = at;
          rec.first_skip_reason = std::string(decode_error_name(e)) + ": " + detail;
        }
        ++rec.skipped_regions;
        in_skip = true;
      }
      // Resynchronise: the next chunk starts at a later magic.
      size_t next = at + 1;
      while (next + 4 <= size) {
        uint32_t m;
        std::memcpy(&m, data + next, 4);
        if (m == kMagic) break;
        ++next;
      }
      if (next + 4 > size) next = size;
      rec.skipped_bytes += next - at;
      at = next;
      continue;
    }
    in_skip = false;
    if (first) {
      if (view.header.kind != PacketKind::Rig) {
        return {COMOCAP_ERROR_PARSE, origin + ": offset 0: a recording starts with its rig chunk"};
      }
      first = false;
    }
    switch (view.header.kind) {
      case PacketKind::Rig:
        if (!rec.has_rig) {
          rec.rig_json = rig_text(view);
          Status s = parse_rig_json(rec.rig_json, origin + " (rig chunk at offset " + std::to_string(at) + ")", &rec.rig);
          if (!s) return s;
          rec.has_rig = true;
        }
        break;
      case PacketKind::Measurements: {
        RecordedChunk chunk;
        chunk.sequence = view.header.sequence;
        chunk.ranges.reserve(view.header.record_count);
        for (size_t i = 0; i < view.header.record_count; ++i) chunk.ranges.push_back(range_record(view, i));
        rec.chunks.push_back(std::move(chunk));
        break;
      }
      case PacketKind::Truth:
        for (size_t i = 0; i < view.header.record_count; ++i) rec.truth.push_back(truth_record(view, i));
        break;
      case PacketKind::Clock:
        rec.clocks.push_back(clock_record(view));
        break;
    }
    at += view.packet_bytes;
  }
  if (first) return {COMOCAP_ERROR_TRUNCATED, origin + ": empty file, not a recording"};
  *out = std::move(rec);
  return Status::ok();
}

Status read_recording(const std::string& path, Recording* out) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return {COMOCAP_ERROR_FILE_IO, path + ": cannot open"};
  const std::streamoff size = in.tellg();
  if (size < 0) return {COMOCAP_ERROR_FILE_IO, path + ": cannot tell its size"};
  // The size is checked before anything is allocated for it.
  if (static_cast<uint64_t>(size) > limits::kMaxRecordingFileBytes)
    return {COMOCAP_ERROR_FILE_IO, path + ": the file has " + std::to_string(size) + " bytes, at most " +
                                       std::to_string(limits::kMaxRecordingFileBytes) +
                                       " (limits::kMaxRecordingFileBytes); split long sessions into several recordings"};
  std::vector<unsigned char> bytes(static_cast<size_t>(size));
  in.seekg(0);
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size))
    return {COMOCAP_ERROR_FILE_IO, path + ": read failed"};
  return parse_recording(bytes.data(), bytes.size(), path, out);
}

}  // namespace comocap::io
