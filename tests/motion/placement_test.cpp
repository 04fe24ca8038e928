#include "motion/placement.hpp"

#include <gtest/gtest.h>

namespace comocap::sim {
namespace {

const std::string kData = COMOCAP_TEST_DATA_DIR "/sim/";

TEST(Placement, DefaultMatchesFigure2) {
  const Placement p = default_placement();
  ASSERT_EQ(p.sites.size(), 13u);
  int head = 0, torso = 0, arms = 0, legs = 0;
  for (const auto& s : p.sites) {
    if (s.name == "head") ++head;
    if (s.name == "chest" || s.name == "pelvis") ++torso;
    if (s.name.find("shoulder") != std::string::npos || s.name.find("elbow") != std::string::npos ||
        s.name.find("wrist") != std::string::npos)
      ++arms;
    if (s.name.find("knee") != std::string::npos || s.name.find("ankle") != std::string::npos) ++legs;
  }
  EXPECT_EQ(head, 1);
  EXPECT_EQ(torso, 2);
  EXPECT_EQ(arms, 6);
  EXPECT_EQ(legs, 4);
}

TEST(Placement, JsonErrorsNameFileAndLine) {
  Placement p;
  p.sites.push_back({"keep", "Hips", Vec3::Zero()});
  Status s = load_placement_json(kData + "placement_bad_offset.json", &p);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_NE(s.message().find("placement_bad_offset.json:3:"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("offset"), std::string::npos);
  EXPECT_EQ(p.sites.size(), 1u);  // untouched
  s = parse_placement_json("{\"sites\": [", "mem.json", &p);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_NE(s.message().find("mem.json:1: not valid JSON"), std::string::npos) << s.message();
  s = parse_placement_json("{\"sites\": [{\"name\": \"a\", \"joint\": \"X\"}, {\"name\": \"a\", \"joint\": \"Y\"}]}", "m", &p);
  EXPECT_NE(s.message().find("appears twice"), std::string::npos) << s.message();
  EXPECT_EQ(load_placement_json(kData + "nope.json", &p).code(), COMOCAP_ERROR_FILE_IO);
}

// Deep nesting is refused before the document is built, at the line where it passes the limit;
// brackets inside strings do not count.
TEST(Placement, DeepJsonNestingRefused) {
  Placement p;
  const std::string deep = "{\"sites\":\n" + std::string(100000, '[') + std::string(100000, ']') + "}";
  Status s = parse_placement_json(deep, "deep.json", &p);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_EQ(s.message().rfind("deep.json:2: the JSON nests deeper than 64 levels", 0), 0u) << s.message();
  const std::string quoted = "{\"sites\": [{\"name\": \"" + std::string(100, '[') + "\\\"{\", \"joint\": \"Hips\"}]}";
  s = parse_placement_json(quoted, "quoted.json", &p);
  EXPECT_TRUE(s.is_ok()) << s.message();
  EXPECT_EQ(p.sites[0].name, std::string(100, '[') + "\"{");
}

TEST(Layout, NamedLayoutsAndJson) {
  Layout l;
  ASSERT_TRUE(make_layout("paper2", &l).is_ok());
  EXPECT_EQ(l.transceivers.size(), 2u);
  ASSERT_TRUE(make_layout("room4", &l).is_ok());
  EXPECT_EQ(l.transceivers.size(), 4u);
  ASSERT_TRUE(make_layout("room8", &l).is_ok());
  EXPECT_EQ(l.transceivers.size(), 8u);
  ASSERT_TRUE(make_layout(kData + "layout_axes.json", &l).is_ok());
  ASSERT_EQ(l.transceivers.size(), 3u);
  EXPECT_EQ(l.transceivers[1].name, "y");
  EXPECT_TRUE(l.transceivers[2].position.isApprox(Vec3(0, 0, 1)));
  const Status s = make_layout(kData + "layout_bad.json", &l);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_NE(s.message().find("layout_bad.json:2:"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("environment[1]"), std::string::npos) << s.message();
  EXPECT_EQ(l.transceivers.size(), 3u);
  EXPECT_EQ(make_layout("room5", &l).code(), COMOCAP_ERROR_FILE_IO);
}

}  // namespace
}  // namespace comocap::sim
