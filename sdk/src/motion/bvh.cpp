#include "motion/bvh.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string_view>
#include <unordered_map>

#include "core/limits.hpp"
#include "motion/text_file.hpp"

namespace comocap::sim {

namespace {

bool blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// strtod/strtol need a terminated string: short tokens (every number of a real file) go through a
// stack buffer, longer ones through a copy.
template <typename F>
auto with_cstr(std::string_view s, F&& f) {
  char buf[64];
  if (s.size() < sizeof buf) {
    s.copy(buf, s.size());
    buf[s.size()] = '\0';
    return f(buf);
  }
  const std::string copy(s);
  return f(copy.c_str());
}

bool parse_double(std::string_view s, double* out) {
  if (s.empty()) return false;
  return with_cstr(s, [&](const char* c) {
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(c, &end);
    if (end != c + s.size() || errno == ERANGE || !std::isfinite(v)) return false;
    *out = v;
    return true;
  });
}

bool parse_int(std::string_view s, long* out) {
  if (s.empty()) return false;
  return with_cstr(s, [&](const char* c) {
    errno = 0;
    char* end = nullptr;
    const long v = std::strtol(c, &end, 10);
    if (end != c + s.size() || errno == ERANGE) return false;
    *out = v;
    return true;
  });
}

bool all_digits(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

bool channel_from_name(std::string_view s, BvhChannel* out) {
  static const struct {
    const char* name;
    BvhChannel ch;
  } kNames[] = {{"Xposition", BvhChannel::Xposition}, {"Yposition", BvhChannel::Yposition},
                {"Zposition", BvhChannel::Zposition}, {"Xrotation", BvhChannel::Xrotation},
                {"Yrotation", BvhChannel::Yrotation}, {"Zrotation", BvhChannel::Zrotation}};
  for (const auto& n : kNames) {
    if (s == n.name) {
      *out = n.ch;
      return true;
    }
  }
  return false;
}

// Walks the text without copying it: tokens (blank-separated, any line) for the hierarchy, whole
// lines for the motion section. Lines are numbered from 1 as std::getline would split them.
class Scanner {
 public:
  explicit Scanner(std::string_view text) : text_(text) {}

  struct Token {
    std::string_view text;  // empty at the end of the text
    int line = 0;
    bool line_start = false;  // the first token of its line
  };

  // The next token, skipping blanks and line ends.
  Token token() {
    Token t;
    bool start = pos_ == 0 || text_[pos_ - 1] == '\n';
    for (;;) {
      while (pos_ < text_.size() && blank(text_[pos_])) ++pos_;
      if (pos_ < text_.size() && text_[pos_] == '\n') {
        ++pos_;
        ++line_;
        start = true;
        continue;
      }
      break;
    }
    const size_t begin = pos_;
    while (pos_ < text_.size() && !blank(text_[pos_]) && text_[pos_] != '\n') ++pos_;
    t.text = text_.substr(begin, pos_ - begin);
    t.line = line_;
    t.line_start = start;
    return t;
  }
  // Skips the rest of the current line.
  void skip_line() {
    const size_t nl = text_.find('\n', pos_);
    if (nl == std::string_view::npos) {
      pos_ = text_.size();
    } else {
      pos_ = nl + 1;
      ++line_;
    }
  }
  // The next line (without its '\n'); false at the end of the text. `last`: no line follows.
  bool line(std::string_view* out, int* number, bool* last) {
    if (pos_ >= text_.size()) return false;
    const size_t nl = text_.find('\n', pos_);
    const size_t end = nl == std::string_view::npos ? text_.size() : nl;
    *out = text_.substr(pos_, end - pos_);
    *number = line_;
    *last = end + 1 >= text_.size();
    pos_ = nl == std::string_view::npos ? text_.size() : nl + 1;
    ++line_;
    return true;
  }
  size_t remaining() const { return text_.size() - pos_; }
  // How many lines std::getline would give for the whole text.
  int line_count() const {
    size_t n = 0;
    for (char c : text_) n += c == '\n' ? 1 : 0;
    if (!text_.empty() && text_.back() != '\n') ++n;
    return static_cast<int>(n);
  }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int line_ = 1;
};

// The blank-separated fields of one line, counted without storing them.
size_t count_fields(std::string_view line) {
  size_t n = 0, i = 0;
  while (i < line.size()) {
    while (i < line.size() && blank(line[i])) ++i;
    if (i == line.size()) break;
    ++n;
    while (i < line.size() && !blank(line[i])) ++i;
  }
  return n;
}
// The field after position *i (advanced past it); empty at the end of the line.
std::string_view next_field(std::string_view line, size_t* i) {
  while (*i < line.size() && blank(line[*i])) ++*i;
  const size_t begin = *i;
  while (*i < line.size() && !blank(line[*i])) ++*i;
  return line.substr(begin, *i - begin);
}

// The hierarchy, read with an explicit stack of the open joints (no recursion on the file's
// nesting), up to the line that starts with MOTION.
class HierarchyParser {
 public:
  HierarchyParser(Scanner* scanner, const std::string& origin) : in_(*scanner), origin_(origin) {}

  Status parse(std::vector<BvhJoint>* joints, int* channel_count) {
    COMOCAP_RETURN_IF_ERROR(expect("HIERARCHY"));
    COMOCAP_RETURN_IF_ERROR(expect("ROOT"));
    struct Open {
      int joint;
      bool end_site;
    };
    std::vector<Open> open;
    COMOCAP_RETURN_IF_ERROR(joint_body(-1, false, 0, joints));
    open.push_back({0, false});
    while (!open.empty()) {
      Scanner::Token t;
      COMOCAP_RETURN_IF_ERROR(next(&t, "\"}\""));
      if (t.text == "}") {
        open.pop_back();
        continue;
      }
      if (open.back().end_site) return error(COMOCAP_ERROR_PARSE, t.line, "expected \"}\" to close an End Site");
      const bool end_site = t.text == "End";
      if (!end_site && t.text != "JOINT") {
        return error(COMOCAP_ERROR_PARSE, t.line,
                     "unexpected \"" + std::string(t.text) + "\" (expected JOINT, End Site or \"}\")");
      }
      if (joints->size() >= static_cast<size_t>(limits::kMaxBvhJoints)) {
        return error(COMOCAP_ERROR_PARSE, t.line,
                     "more than " + std::to_string(limits::kMaxBvhJoints) +
                         " joints (end sites included), the limit of one hierarchy");
      }
      COMOCAP_RETURN_IF_ERROR(joint_body(open.back().joint, end_site, t.line, joints));
      open.push_back({static_cast<int>(joints->size()) - 1, end_site});
    }
    const Scanner::Token after = in_.token();
    if (after.text.empty()) {
      return error(COMOCAP_ERROR_TRUNCATED, in_.line_count(), "file ends before the MOTION section");
    }
    if (!is_motion(after)) {
      return error(COMOCAP_ERROR_PARSE, after.line,
                   "unexpected \"" + std::string(after.text) + "\" after the root joint (expected MOTION)");
    }
    *channel_count = channels_;
    return Status::ok();
  }

 private:
  static bool is_motion(const Scanner::Token& t) { return t.line_start && t.text == "MOTION"; }
  Status error(comocap_result code, int line, const std::string& what) const {
    return {code, origin_ + ":" + std::to_string(line) + ": " + what};
  }
  // The hierarchy ends at the end of the text or at the line that starts with MOTION.
  Status next(Scanner::Token* out, const std::string& what) {
    const Scanner::Token t = in_.token();
    if (t.text.empty() || is_motion(t)) {
      return error(COMOCAP_ERROR_TRUNCATED, t.text.empty() ? in_.line_count() : t.line,
                   "file ends inside the hierarchy, expected " + what);
    }
    *out = t;
    return Status::ok();
  }
  Status expect(const char* word) {
    Scanner::Token t;
    COMOCAP_RETURN_IF_ERROR(next(&t, "\"" + std::string(word) + "\""));
    if (t.text != word) {
      return error(COMOCAP_ERROR_PARSE, t.line,
                   "expected \"" + std::string(word) + "\", found \"" + std::string(t.text) + "\"");
    }
    return Status::ok();
  }
  Status number(double* out) {
    Scanner::Token t;
    COMOCAP_RETURN_IF_ERROR(next(&t, "a number"));
    if (!parse_double(t.text, out)) {
      return error(COMOCAP_ERROR_PARSE, t.line, "\"" + std::string(t.text) + "\" is not a number");
    }
    return Status::ok();
  }

  // After ROOT/JOINT: name { OFFSET x y z CHANNELS n ... ; after End: Site { OFFSET x y z. The
  // children and the closing brace are left to the caller's loop.
  Status joint_body(int parent, bool end_site, int keyword_line, std::vector<BvhJoint>* joints) {
    BvhJoint j;
    j.parent = parent;
    j.end_site = end_site;
    int name_line = keyword_line;
    if (end_site) {
      COMOCAP_RETURN_IF_ERROR(expect("Site"));
      j.name = (*joints)[static_cast<size_t>(parent)].name + "_end";
    } else {
      Scanner::Token name;
      COMOCAP_RETURN_IF_ERROR(next(&name, "a joint name"));
      if (name.text == "{") return error(COMOCAP_ERROR_PARSE, name.line, "a joint without a name");
      j.name = std::string(name.text);
      name_line = name.line;
      const auto first = name_line_.find(j.name);
      if (first != name_line_.end()) {
        return error(COMOCAP_ERROR_PARSE, name.line,
                     "joint \"" + j.name + "\" appears twice (first at line " + std::to_string(first->second) + ")");
      }
    }
    COMOCAP_RETURN_IF_ERROR(expect("{"));
    COMOCAP_RETURN_IF_ERROR(expect("OFFSET"));
    for (int a = 0; a < 3; ++a) COMOCAP_RETURN_IF_ERROR(number(&j.offset[a]));
    j.channel_offset = channels_;
    if (!end_site) {
      COMOCAP_RETURN_IF_ERROR(expect("CHANNELS"));
      Scanner::Token count;
      COMOCAP_RETURN_IF_ERROR(next(&count, "a channel count"));
      long n = 0;
      if (!parse_int(count.text, &n) || n < 0 || n > 6) {
        return error(COMOCAP_ERROR_PARSE, count.line,
                     "channel count \"" + std::string(count.text) + "\" must be an integer from 0 to 6");
      }
      for (long c = 0; c < n; ++c) {
        Scanner::Token ch;
        COMOCAP_RETURN_IF_ERROR(next(&ch, "a channel name"));
        BvhChannel channel;
        if (!channel_from_name(ch.text, &channel)) {
          return error(COMOCAP_ERROR_PARSE, ch.line,
                       "unknown channel \"" + std::string(ch.text) + "\" in joint \"" + j.name +
                           "\" (expected X/Y/Z position or rotation)");
        }
        j.channels.push_back(channel);
      }
      channels_ += static_cast<int>(n);  // at most 6 x kMaxBvhJoints
    }
    // End sites' names are taken too (a later joint may not reuse one), but may repeat a name.
    name_line_.emplace(j.name, name_line);
    joints->push_back(std::move(j));
    return Status::ok();
  }

  Scanner& in_;
  const std::string& origin_;
  int channels_ = 0;
  std::unordered_map<std::string, int> name_line_;  // joint name -> line of its first use
};

}  // namespace

Status parse_bvh(const std::string& text, const std::string& origin, double unit_m, BvhClip* out) {
  if (!(unit_m > 0.0) || !std::isfinite(unit_m)) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, origin + ": unit_m must be a positive number"};
  }
  if (text.size() > limits::kMaxMotionFileBytes) {
    return {COMOCAP_ERROR_PARSE, origin + ": " + std::to_string(text.size()) + " bytes, more than the limit of " +
                                     std::to_string(limits::kMaxMotionFileBytes) + " bytes"};
  }
  auto err = [&](comocap_result code, int line, const std::string& what) {
    return Status(code, origin + ":" + std::to_string(line) + ": " + what);
  };
  Scanner in(text);
  BvhClip clip;
  clip.unit_m = unit_m;
  {
    HierarchyParser hierarchy(&in, origin);
    COMOCAP_RETURN_IF_ERROR(hierarchy.parse(&clip.joints, &clip.channel_count));
  }
  in.skip_line();  // the rest of the MOTION line

  // Header lines: "Frames: N" and "Frame Time: t".
  std::string_view line;
  int line_no = 0;
  bool last = false;
  auto next_nonblank = [&]() {
    while (in.line(&line, &line_no, &last)) {
      if (count_fields(line) > 0) return true;
    }
    return false;
  };
  if (!next_nonblank()) return err(COMOCAP_ERROR_TRUNCATED, in.line_count(), "file ends before \"Frames:\"");
  long frames = 0;
  {
    size_t i = 0;
    const size_t n = count_fields(line);
    const std::string_view key = next_field(line, &i), value = next_field(line, &i);
    if (n == 2 && key == "Frames:" && all_digits(value) && (!parse_int(value, &frames) || frames > limits::kMaxBvhFrames)) {
      const uint64_t width = static_cast<uint64_t>(clip.channel_count);
      const uint64_t can_hold = width == 0 ? 0 : (static_cast<uint64_t>(in.remaining()) + 1) / (2 * width);
      return err(COMOCAP_ERROR_PARSE, line_no,
                 "Frames: " + std::string(value) + " declared, more than the limit of " +
                     std::to_string(limits::kMaxBvhFrames) + " frames (and the rest of the file can hold at most " +
                     std::to_string(can_hold) + ")");
    }
    if (n != 2 || key != "Frames:" || !parse_int(value, &frames) || frames < 0) {
      return err(COMOCAP_ERROR_PARSE, line_no, "expected \"Frames: N\" with N a non-negative integer");
    }
  }
  const int frames_line = line_no;
  if (!next_nonblank()) return err(COMOCAP_ERROR_TRUNCATED, in.line_count(), "file ends before \"Frame Time:\"");
  double frame_time = 0.0;
  {
    size_t i = 0;
    const size_t n = count_fields(line);
    const std::string_view k1 = next_field(line, &i), k2 = next_field(line, &i), value = next_field(line, &i);
    if (n != 3 || k1 != "Frame" || k2 != "Time:" || !parse_double(value, &frame_time) || !(frame_time > 0.0)) {
      return err(COMOCAP_ERROR_PARSE, line_no, "expected \"Frame Time: T\" with T a positive number");
    }
    if (frame_time < limits::kMinBvhFrameTime || frame_time > limits::kMaxBvhFrameTime) {
      std::ostringstream what;
      what << "Frame Time: " << value << " s lies outside [" << limits::kMinBvhFrameTime << ", "
           << limits::kMaxBvhFrameTime << "] s";
      return err(COMOCAP_ERROR_PARSE, line_no, what.str());
    }
  }

  // The declared size against the limits, before anything is allocated from it. The memory
  // reserved is also held to what the rest of the file can possibly hold (each value takes at
  // least one character and a separator, the file's last one needs none): a count the file cannot
  // fulfil is then refused as a truncated file once its frames run out, as one cut off would be.
  const uint64_t width = static_cast<uint64_t>(clip.channel_count);
  const uint64_t declared = static_cast<uint64_t>(frames);  // <= kMaxBvhFrames
  const uint64_t can_hold = width == 0 ? 0 : (static_cast<uint64_t>(in.remaining()) + 1) / (2 * width);
  if (declared * width > limits::kMaxBvhValues) {  // both factors are bounded: no overflow
    return err(COMOCAP_ERROR_PARSE, frames_line,
               "Frames: " + std::to_string(frames) + " x " + std::to_string(width) + " channels = " +
                   std::to_string(declared * width) + " values, more than the limit of " +
                   std::to_string(limits::kMaxBvhValues) + " (the rest of the file can hold at most " +
                   std::to_string(can_hold) + " frames)");
  }
  clip.motion.reserve(static_cast<size_t>(std::min(declared, can_hold) * width));
  long frame = 0;
  while (in.line(&line, &line_no, &last)) {
    const size_t n = count_fields(line);
    if (n == 0) continue;
    if (frame >= frames) {
      return err(COMOCAP_ERROR_PARSE, line_no,
                 "frame count mismatch: \"Frames:\" says " + std::to_string(frames) +
                     " but there are more data lines");
    }
    if (n != width) {
      // A short final line is a file cut off mid-frame.
      const comocap_result code = (last && n < width) ? COMOCAP_ERROR_TRUNCATED : COMOCAP_ERROR_PARSE;
      return err(code, line_no,
                 "frame " + std::to_string(frame) + " has " + std::to_string(n) + " values, the hierarchy has " +
                     std::to_string(width) + " channels");
    }
    size_t i = 0;
    for (size_t c = 0; c < n; ++c) {
      const std::string_view v = next_field(line, &i);
      double x = 0.0;
      if (!parse_double(v, &x)) {
        return err(COMOCAP_ERROR_PARSE, line_no,
                   "\"" + std::string(v) + "\" is not a number (frame " + std::to_string(frame) + ")");
      }
      clip.motion.push_back(x);
    }
    ++frame;
  }
  if (frame != frames) {
    return err(COMOCAP_ERROR_TRUNCATED, in.line_count(),
               "file ends after " + std::to_string(frame) + " of the " + std::to_string(frames) +
                   " frames that \"Frames:\" announces at line " + std::to_string(frames_line));
  }
  clip.frames = static_cast<int>(frames);
  clip.frame_time = frame_time;
  *out = std::move(clip);
  return Status::ok();
}

Status load_bvh(const std::string& path, double unit_m, BvhClip* out) {
  std::string text;
  COMOCAP_RETURN_IF_ERROR(read_text_file(path, limits::kMaxMotionFileBytes, &text));
  return parse_bvh(text, path, unit_m, out);
}

int BvhClip::joint_index(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

void BvhClip::world_transforms(int frame, std::vector<Eigen::Isometry3d>* out) const {
  out->resize(joints.size());
  if (frames <= 0) {
    for (auto& t : *out) t.setIdentity();
    return;
  }
  const int f = frame < 0 ? 0 : (frame >= frames ? frames - 1 : frame);
  const double* row = motion.data() + static_cast<size_t>(f) * static_cast<size_t>(channel_count);
  constexpr double kDeg = M_PI / 180.0;
  for (size_t i = 0; i < joints.size(); ++i) {
    const BvhJoint& j = joints[i];
    Eigen::Vector3d translation = j.offset;
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    for (size_t c = 0; c < j.channels.size(); ++c) {
      const double v = row[j.channel_offset + static_cast<int>(c)];
      switch (j.channels[c]) {
        case BvhChannel::Xposition: translation.x() += v; break;
        case BvhChannel::Yposition: translation.y() += v; break;
        case BvhChannel::Zposition: translation.z() += v; break;
        // Rotations compose in list order: R = R_first * R_second * R_third.
        case BvhChannel::Xrotation:
          rotation = rotation * Eigen::AngleAxisd(v * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
          break;
        case BvhChannel::Yrotation:
          rotation = rotation * Eigen::AngleAxisd(v * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
          break;
        case BvhChannel::Zrotation:
          rotation = rotation * Eigen::AngleAxisd(v * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
          break;
      }
    }
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
    local.linear() = rotation;
    local.translation() = translation * unit_m;
    (*out)[i] = j.parent < 0 ? local : (*out)[static_cast<size_t>(j.parent)] * local;
  }
}

void BvhClip::world_positions(int frame, std::vector<Eigen::Vector3d>* out) const {
  // Positions need the rotations on the way down; a per-thread scratch keeps this allocation-free
  // after the first call.
  thread_local std::vector<Eigen::Isometry3d> scratch;
  world_transforms(frame, &scratch);
  out->resize(joints.size());
  for (size_t i = 0; i < joints.size(); ++i) (*out)[i] = scratch[i].translation();
}

}  // namespace comocap::sim
