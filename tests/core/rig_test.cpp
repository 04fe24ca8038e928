// Rigs: building, validation and the JSON rig file, including malformed files.
#include "core/rig.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "core/limits.hpp"

namespace comocap {
namespace {

const char* kGood = R"({
  "users": [{"id": 1, "name": "alice", "transceivers": [{"id": 10, "name": "head"}, {"id": 11}]},
            {"id": 2, "transceivers": [{"id": 20}]}],
  "environment": [{"id": 100, "name": "corner", "position": [0, 2.5, 0], "sigma": 0.001}]
})";

TEST(Rig, ParsesAndRoundTrips) {
  Rig rig;
  ASSERT_TRUE(parse_rig_json(kGood, "good.json", &rig));
  EXPECT_EQ(rig.users().size(), 2u);
  EXPECT_EQ(rig.body_count(), 3u);
  EXPECT_EQ(rig.environment_count(), 1u);
  EXPECT_TRUE(rig.validate());
  const TransceiverDesc& c = rig.transceivers()[static_cast<size_t>(rig.transceiver_index(100))];
  EXPECT_TRUE(c.position.isApprox(Vec3(0, 2.5, 0)));
  EXPECT_DOUBLE_EQ(c.position_sigma, 0.001);
  Rig again;
  ASSERT_TRUE(parse_rig_json(rig_to_json(rig), "round trip", &again));
  EXPECT_EQ(rig_to_json(again), rig_to_json(rig));
}

TEST(Rig, MalformedFilesNameTheProblem) {
  struct Case {
    const char* text;
    comocap_result code;
    const char* mentions;
  };
  const Case cases[] = {
      {"{", COMOCAP_ERROR_PARSE, "not valid JSON"},
      {"[]", COMOCAP_ERROR_PARSE, "top level"},
      {R"({"users": 3})", COMOCAP_ERROR_PARSE, "\"users\""},
      {R"({"users": [{"name": "x", "transceivers": []}]})", COMOCAP_ERROR_PARSE, "users[0]"},
      {R"({"users": [{"id": -4, "transceivers": []}]})", COMOCAP_ERROR_PARSE, "users[0]"},
      {R"({"users": [{"id": 1}]})", COMOCAP_ERROR_PARSE, "transceivers"},
      {R"({"users": [{"id": 1, "transceivers": [{"id": 5}, {"id": 5}]}]})", COMOCAP_ERROR_DUPLICATE_ID, "users[0].transceivers[1]"},
      {R"({"users": [{"id": 1, "transceivers": []}, {"id": 1, "transceivers": []}]})", COMOCAP_ERROR_DUPLICATE_ID, "users[1]"},
      {R"({"users": [{"id": 1, "transceivers": [{"id": 5}]}], "environment": [{"id": 5, "position": [0, 1, 2]}]})", COMOCAP_ERROR_DUPLICATE_ID, "environment[0]"},
      {R"({"users": [], "environment": [{"id": 9, "position": [0, 1]}]})", COMOCAP_ERROR_PARSE, "environment[0]"},
      {R"({"users": [], "environment": [{"id": 9, "position": [0, 1, "z"]}]})", COMOCAP_ERROR_PARSE, "position"},
      {R"({"users": [], "environment": [{"id": 9, "position": [0, 1, 2], "sigma": -1}]})", COMOCAP_ERROR_SIGMA_INVALID, "environment[0]"},
  };
  for (const Case& c : cases) {
    Rig rig;
    ASSERT_TRUE(rig.add_user({7, "kept"}));
    const Status s = parse_rig_json(c.text, "bad.json", &rig);
    EXPECT_EQ(s.code(), c.code) << c.text;
    EXPECT_NE(s.message().find(c.mentions), std::string::npos) << s.message();
    EXPECT_EQ(s.message().rfind("bad.json: ", 0), 0u) << "every message names the file: " << s.message();
    EXPECT_EQ(rig.users().size(), 1u) << "a failed parse must leave the rig as it was";
  }
}

TEST(Rig, MissingFileIsFileIo) {
  Rig rig;
  const Status s = load_rig_json("/nonexistent/rig.json", &rig);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_FILE_IO);
  EXPECT_NE(s.message().find("/nonexistent/rig.json"), std::string::npos);
}

TEST(Rig, ReservedAndNonFiniteValuesAreRefused) {
  Rig rig;
  EXPECT_EQ(rig.add_user({kEnvironmentUser, "env"}).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  TransceiverDesc t;
  t.id = 3;
  t.position = Vec3(std::nan(""), 0, 0);
  EXPECT_EQ(rig.add_transceiver(t).code(), COMOCAP_ERROR_NOT_FINITE);
  EXPECT_EQ(rig.transceivers().size(), 0u);
}


TEST(Rig, UsersAndTransceiversBeyondTheLimitsAreRefused) {
  Rig rig;
  for (uint32_t u = 1; u <= limits::kMaxUsers; ++u) ASSERT_TRUE(rig.add_user({u, ""}));
  Status s = rig.add_user({limits::kMaxUsers + 1, ""});
  EXPECT_EQ(s.code(), COMOCAP_ERROR_RIG_INVALID);
  EXPECT_NE(s.message().find("at most 4096 (limits::kMaxUsers)"), std::string::npos) << s.message();
  EXPECT_EQ(rig.users().size(), limits::kMaxUsers);
  // One user's body transceivers.
  TransceiverDesc t;
  t.user = 1;
  for (uint32_t k = 0; k < limits::kMaxTransceiversPerUser; ++k) {
    t.id = 1000000 + k;
    ASSERT_TRUE(rig.add_transceiver(t));
  }
  t.id = 2000000;
  s = rig.add_transceiver(t);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_RIG_INVALID);
  EXPECT_NE(s.message().find("user 1 wears 256 transceivers already, at most 256 per user"), std::string::npos)
      << s.message();
  t.user = 2;
  EXPECT_TRUE(rig.add_transceiver(t)) << "another user may still wear one";
  // Every transceiver of the rig.
  uint32_t id = 3000000;
  for (uint32_t u = 3; rig.transceivers().size() < limits::kMaxTransceivers; ++u) {
    t.user = u;
    for (uint32_t k = 0; k < limits::kMaxTransceiversPerUser && rig.transceivers().size() < limits::kMaxTransceivers; ++k) {
      t.id = id++;
      ASSERT_TRUE(rig.add_transceiver(t));
    }
  }
  TransceiverDesc env;
  env.id = id;
  s = rig.add_transceiver(env);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_RIG_INVALID);
  EXPECT_NE(s.message().find("at most 65536 (limits::kMaxTransceivers)"), std::string::npos) << s.message();
  EXPECT_EQ(rig.transceivers().size(), limits::kMaxTransceivers);
}

TEST(Rig, RigFilesBeyondTheLimitsAreRefused) {
  // 4097 users in a file: refused at the user past the limit, located.
  std::string text = "{\"users\": [";
  for (uint32_t u = 1; u <= limits::kMaxUsers + 1; ++u) {
    text += (u > 1 ? ", " : "") + std::string("{\"id\": ") + std::to_string(u) + ", \"transceivers\": [{\"id\": " +
            std::to_string(100000 + u) + "}]}";
  }
  text += "], \"environment\": [{\"id\": 1, \"position\": [0, 0, 0]}]}";
  Rig rig;
  Status s = parse_rig_json(text, "many.json", &rig);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_RIG_INVALID);
  EXPECT_NE(s.message().find("many.json: users[4096]"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("limits::kMaxUsers"), std::string::npos) << s.message();
  // 257 transceivers on one user.
  text = "{\"users\": [{\"id\": 1, \"transceivers\": [";
  for (uint32_t k = 0; k <= limits::kMaxTransceiversPerUser; ++k) text += (k ? ", " : "") + std::string("{\"id\": ") + std::to_string(10 + k) + "}";
  text += "]}]}";
  s = parse_rig_json(text, "worn.json", &rig);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_RIG_INVALID);
  EXPECT_NE(s.message().find("worn.json: users[0].transceivers[256]"), std::string::npos) << s.message();
  // A file over kMaxRigFileBytes is refused before it is read (a sparse file: no disk used).
  const std::string path = ::testing::TempDir() + "rig_too_large.json";
  {
    std::ofstream out(path, std::ios::binary);
    out << "{}";
  }
  ASSERT_EQ(truncate(path.c_str(), static_cast<off_t>(limits::kMaxRigFileBytes) + 1), 0);
  s = load_rig_json(path, &rig);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_RIG_INVALID);
  EXPECT_NE(s.message().find(path + ": the file has 67108865 bytes, at most 67108864 (limits::kMaxRigFileBytes)"),
            std::string::npos) << s.message();
  std::remove(path.c_str());
}

// A rig file nesting 200,000 levels deep (in an unknown member, where nothing reads it) is refused
// before nlohmann-json builds a value whose copies and comparisons would recurse that deep.
TEST(Rig, DeeplyNestedFilesAreRefusedBeforeParsing) {
  std::string text = "{\"extra\": " + std::string(200000, '[') + std::string(200000, ']') +
                     ", \"users\": [], \"environment\": []}";
  Rig rig;
  const Status s = parse_rig_json(text, "deep.json", &rig);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_NE(s.message().find("deep.json:1: the JSON nests deeper than 64 levels of arrays and objects at byte offset 73"), std::string::npos)
      << s.message();
}

}  // namespace
}  // namespace comocap
