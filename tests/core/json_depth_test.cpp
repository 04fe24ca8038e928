// The nesting guard in front of the recursive JSON parsers (rig files, placements).
#include <gtest/gtest.h>

#include <string>

#include "core/json_depth.hpp"

namespace comocap {
namespace {

std::string nested(int depth, const std::string& inner = "1") {
  std::string s;
  for (int i = 0; i < depth; ++i) s += (i % 2) ? "{\"k\":" : "[";
  s += inner;
  for (int i = depth - 1; i >= 0; --i) s += (i % 2) ? "}" : "]";
  return s;
}

TEST(JsonDepth, AtTheLimitPassesOneDeeperIsRefusedWithTheOffset) {
  EXPECT_TRUE(check_json_depth(nested(limits::kMaxJsonDepth), "a.json", COMOCAP_ERROR_PARSE).is_ok());
  const Status s = check_json_depth(nested(limits::kMaxJsonDepth + 1), "a.json", COMOCAP_ERROR_PARSE);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_NE(s.message().find("a.json:1: the JSON nests deeper than 64 levels"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("kMaxJsonDepth"), std::string::npos) << s.message();
}

TEST(JsonDepth, AMillionLevelsAreRefusedInOnePass) {
  const std::string deep(1000000, '[');
  const Status s = check_json_depth(deep, "deep.json", COMOCAP_ERROR_RIG_INVALID);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_RIG_INVALID);
  EXPECT_NE(s.message().find("at byte offset " + std::to_string(limits::kMaxJsonDepth) + " "), std::string::npos)
      << s.message();
}

TEST(JsonDepth, BracketsInsideStringsAndEscapesDoNotCount) {
  const std::string brackets(1000, '[');
  EXPECT_TRUE(check_json_depth("{\"name\": \"" + brackets + "\"}", "s.json", COMOCAP_ERROR_PARSE).is_ok());
  // An escaped quote does not end the string; an escaped backslash does not escape the quote.
  EXPECT_TRUE(check_json_depth("[\"\\\"" + brackets + "\"]", "s.json", COMOCAP_ERROR_PARSE).is_ok());
  EXPECT_FALSE(check_json_depth("[\"\\\\\"" + brackets + "\"]", "s.json", COMOCAP_ERROR_PARSE).is_ok());
}

TEST(JsonDepth, ClosingMoreThanOpenedDoesNotUnderflow) {
  EXPECT_TRUE(check_json_depth("]]]]}}}" + nested(10), "c.json", COMOCAP_ERROR_PARSE).is_ok());
  EXPECT_FALSE(check_json_depth("]]]]" + nested(limits::kMaxJsonDepth + 1), "c.json", COMOCAP_ERROR_PARSE).is_ok());
}

}  // namespace
}  // namespace comocap
