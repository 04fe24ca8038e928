// A guard in front of recursive JSON parsers (nlohmann-json, tinygltf): one iterative pass that
// refuses text nesting arrays and objects deeper than a limit, before the parser could overflow
// the caller's stack. Brackets inside strings (with their backslash escapes) do not count.
#pragma once

#include <cstddef>
#include <string>

#include "core/limits.hpp"
#include "core/status.hpp"

namespace comocap {

// `code` with "<name>:<line>: the JSON nests deeper than D levels ... at byte offset N" when it nests
// deeper than `max_depth`; ok otherwise (whether the text is valid JSON is the parser's business).
Status check_json_depth(const char* text, size_t size, const std::string& name, comocap_result code,
                        int max_depth = limits::kMaxJsonDepth);
inline Status check_json_depth(const std::string& text, const std::string& name, comocap_result code,
                               int max_depth = limits::kMaxJsonDepth) {
  return check_json_depth(text.data(), text.size(), name, code, max_depth);
}

}  // namespace comocap
