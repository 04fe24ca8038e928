#include "core/json_depth.hpp"

namespace comocap {

Status check_json_depth(const char* text, size_t size, const std::string& name, comocap_result code,
                        int max_depth) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (size_t i = 0; i < size; ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) {
        size_t line = 1;
        for (size_t j = 0; j < i; ++j) line += text[j] == '\n' ? 1 : 0;
        return Status(code, name + ":" + std::to_string(line) + ": the JSON nests deeper than " +
                                std::to_string(max_depth) + " levels of arrays and objects at byte offset " +
                                std::to_string(i) + " (limits::kMaxJsonDepth)");
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return Status::ok();
}

}  // namespace comocap
