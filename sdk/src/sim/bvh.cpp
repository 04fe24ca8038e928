#include "sim/bvh.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace comocap::sim {

namespace {

struct Token {
  std::string text;
  int line;
};

// Splits one line on blanks (spaces, tabs, CR).
void split_line(const std::string& line, int line_no, std::vector<Token>* out) {
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) out->push_back({line.substr(i, j - i), line_no});
    i = j;
  }
}

bool parse_double(const std::string& s, double* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool parse_int(const std::string& s, long* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (end != s.c_str() + s.size() || errno == ERANGE) return false;
  *out = v;
  return true;
}

bool channel_from_name(const std::string& s, BvhChannel* out) {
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

class HierarchyParser {
 public:
  HierarchyParser(const std::vector<Token>& tokens, const std::string& origin, int last_line)
      : tokens_(tokens), origin_(origin), last_line_(last_line) {}

  Status parse(std::vector<BvhJoint>* joints, int* channel_count) {
    COMOCAP_RETURN_IF_ERROR(expect("HIERARCHY"));
    COMOCAP_RETURN_IF_ERROR(expect("ROOT"));
    COMOCAP_RETURN_IF_ERROR(joint_body(-1, false, joints));
    if (pos_ < tokens_.size()) {
      return error(COMOCAP_ERROR_PARSE, tokens_[pos_].line,
                   "unexpected \"" + tokens_[pos_].text + "\" after the root joint (expected MOTION)");
    }
    *channel_count = channels_;
    return Status::ok();
  }

 private:
  Status error(comocap_result code, int line, const std::string& what) const {
    return {code, origin_ + ":" + std::to_string(line) + ": " + what};
  }
  Status truncated(const std::string& what) const {
    return error(COMOCAP_ERROR_TRUNCATED, last_line_, "file ends " + what);
  }
  Status next(const Token** out, const std::string& what) {
    if (pos_ >= tokens_.size()) return truncated("inside the hierarchy, expected " + what);
    *out = &tokens_[pos_++];
    return Status::ok();
  }
  Status expect(const std::string& word) {
    const Token* t = nullptr;
    COMOCAP_RETURN_IF_ERROR(next(&t, "\"" + word + "\""));
    if (t->text != word) {
      return error(COMOCAP_ERROR_PARSE, t->line, "expected \"" + word + "\", found \"" + t->text + "\"");
    }
    return Status::ok();
  }
  Status number(double* out) {
    const Token* t = nullptr;
    COMOCAP_RETURN_IF_ERROR(next(&t, "a number"));
    if (!parse_double(t->text, out)) {
      return error(COMOCAP_ERROR_PARSE, t->line, "\"" + t->text + "\" is not a number");
    }
    return Status::ok();
  }

  // After ROOT/JOINT: name { OFFSET x y z CHANNELS n ... children }. End sites: { OFFSET x y z }.
  Status joint_body(int parent, bool end_site, std::vector<BvhJoint>* joints) {
    BvhJoint j;
    j.parent = parent;
    j.end_site = end_site;
    if (end_site) {
      COMOCAP_RETURN_IF_ERROR(expect("Site"));
      j.name = (*joints)[static_cast<size_t>(parent)].name + "_end";
    } else {
      const Token* name = nullptr;
      COMOCAP_RETURN_IF_ERROR(next(&name, "a joint name"));
      if (name->text == "{") return error(COMOCAP_ERROR_PARSE, name->line, "a joint without a name");
      for (const auto& other : *joints) {
        if (other.name == name->text) {
          return error(COMOCAP_ERROR_PARSE, name->line, "joint \"" + name->text + "\" appears twice");
        }
      }
      j.name = name->text;
    }
    COMOCAP_RETURN_IF_ERROR(expect("{"));
    COMOCAP_RETURN_IF_ERROR(expect("OFFSET"));
    for (int a = 0; a < 3; ++a) COMOCAP_RETURN_IF_ERROR(number(&j.offset[a]));
    j.channel_offset = channels_;
    if (!end_site) {
      COMOCAP_RETURN_IF_ERROR(expect("CHANNELS"));
      const Token* count = nullptr;
      COMOCAP_RETURN_IF_ERROR(next(&count, "a channel count"));
      long n = 0;
      if (!parse_int(count->text, &n) || n < 0 || n > 6) {
        return error(COMOCAP_ERROR_PARSE, count->line,
                     "channel count \"" + count->text + "\" must be an integer from 0 to 6");
      }
      for (long c = 0; c < n; ++c) {
        const Token* ch = nullptr;
        COMOCAP_RETURN_IF_ERROR(next(&ch, "a channel name"));
        BvhChannel channel;
        if (!channel_from_name(ch->text, &channel)) {
          return error(COMOCAP_ERROR_PARSE, ch->line,
                       "unknown channel \"" + ch->text + "\" in joint \"" + j.name +
                           "\" (expected X/Y/Z position or rotation)");
        }
        j.channels.push_back(channel);
      }
      channels_ += static_cast<int>(n);
    }
    const int self = static_cast<int>(joints->size());
    joints->push_back(std::move(j));
    for (;;) {
      const Token* t = nullptr;
      COMOCAP_RETURN_IF_ERROR(next(&t, "\"}\""));
      if (t->text == "}") return Status::ok();
      if (end_site) return error(COMOCAP_ERROR_PARSE, t->line, "expected \"}\" to close an End Site");
      if (t->text == "JOINT") {
        COMOCAP_RETURN_IF_ERROR(joint_body(self, false, joints));
      } else if (t->text == "End") {
        COMOCAP_RETURN_IF_ERROR(joint_body(self, true, joints));
      } else {
        return error(COMOCAP_ERROR_PARSE, t->line,
                     "unexpected \"" + t->text + "\" (expected JOINT, End Site or \"}\")");
      }
    }
  }

  const std::vector<Token>& tokens_;
  const std::string& origin_;
  int last_line_;
  size_t pos_ = 0;
  int channels_ = 0;
};

}  // namespace

Status parse_bvh(const std::string& text, const std::string& origin, double unit_m, BvhClip* out) {
  if (!(unit_m > 0.0) || !std::isfinite(unit_m)) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, origin + ": unit_m must be a positive number"};
  }
  std::vector<std::string> lines;
  {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) lines.push_back(line);
  }
  const int line_count = static_cast<int>(lines.size());
  auto err = [&](comocap_result code, int line, const std::string& what) {
    return Status(code, origin + ":" + std::to_string(line) + ": " + what);
  };

  // Hierarchy: every token up to the line that starts with MOTION.
  std::vector<Token> tokens;
  int motion_line = -1;  // 0-based
  for (int i = 0; i < line_count; ++i) {
    std::vector<Token> line_tokens;
    split_line(lines[static_cast<size_t>(i)], i + 1, &line_tokens);
    if (!line_tokens.empty() && line_tokens[0].text == "MOTION") {
      motion_line = i;
      break;
    }
    tokens.insert(tokens.end(), line_tokens.begin(), line_tokens.end());
  }
  BvhClip clip;
  clip.unit_m = unit_m;
  HierarchyParser hierarchy(tokens, origin, motion_line >= 0 ? motion_line + 1 : line_count);
  COMOCAP_RETURN_IF_ERROR(hierarchy.parse(&clip.joints, &clip.channel_count));
  if (motion_line < 0) {
    return err(COMOCAP_ERROR_TRUNCATED, line_count, "file ends before the MOTION section");
  }

  // Header lines: "Frames: N" and "Frame Time: t".
  int li = motion_line + 1;
  auto next_nonblank = [&]() {
    while (li < line_count) {
      std::vector<Token> t;
      split_line(lines[static_cast<size_t>(li)], li + 1, &t);
      if (!t.empty()) return t;
      ++li;
    }
    return std::vector<Token>();
  };
  std::vector<Token> header = next_nonblank();
  if (header.empty()) return err(COMOCAP_ERROR_TRUNCATED, line_count, "file ends before \"Frames:\"");
  long frames = 0;
  if (header.size() != 2 || header[0].text != "Frames:" || !parse_int(header[1].text, &frames) ||
      frames < 0) {
    return err(COMOCAP_ERROR_PARSE, li + 1, "expected \"Frames: N\" with N a non-negative integer");
  }
  ++li;
  header = next_nonblank();
  if (header.empty()) return err(COMOCAP_ERROR_TRUNCATED, line_count, "file ends before \"Frame Time:\"");
  double frame_time = 0.0;
  if (header.size() != 3 || header[0].text != "Frame" || header[1].text != "Time:" ||
      !parse_double(header[2].text, &frame_time) || !(frame_time > 0.0)) {
    return err(COMOCAP_ERROR_PARSE, li + 1, "expected \"Frame Time: T\" with T a positive number");
  }
  ++li;

  const size_t width = static_cast<size_t>(clip.channel_count);
  clip.motion.reserve(static_cast<size_t>(frames) * width);
  long frame = 0;
  std::vector<Token> values;
  for (; li < line_count; ++li) {
    values.clear();
    split_line(lines[static_cast<size_t>(li)], li + 1, &values);
    if (values.empty()) continue;
    if (frame >= frames) {
      return err(COMOCAP_ERROR_PARSE, li + 1,
                 "frame count mismatch: \"Frames:\" says " + std::to_string(frames) +
                     " but there are more data lines");
    }
    const bool last_line = li == line_count - 1;
    if (values.size() != width) {
      // A short final line is a file cut off mid-frame.
      const comocap_result code =
          (last_line && values.size() < width) ? COMOCAP_ERROR_TRUNCATED : COMOCAP_ERROR_PARSE;
      return err(code, li + 1,
                 "frame " + std::to_string(frame) + " has " + std::to_string(values.size()) +
                     " values, the hierarchy has " + std::to_string(width) + " channels");
    }
    for (const Token& v : values) {
      double x = 0.0;
      if (!parse_double(v.text, &x)) {
        return err(COMOCAP_ERROR_PARSE, li + 1, "\"" + v.text + "\" is not a number (frame " +
                                                    std::to_string(frame) + ")");
      }
      clip.motion.push_back(x);
    }
    ++frame;
  }
  if (frame != frames) {
    return err(COMOCAP_ERROR_TRUNCATED, line_count,
               "file ends after " + std::to_string(frame) + " of the " + std::to_string(frames) +
                   " frames that \"Frames:\" announces");
  }
  clip.frames = static_cast<int>(frames);
  clip.frame_time = frame_time;
  *out = std::move(clip);
  return Status::ok();
}

Status load_bvh(const std::string& path, double unit_m, BvhClip* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {COMOCAP_ERROR_FILE_IO, path + ": cannot open"};
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return {COMOCAP_ERROR_FILE_IO, path + ": read error"};
  return parse_bvh(ss.str(), path, unit_m, out);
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
