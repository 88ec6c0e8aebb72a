#include "sketchanim/core/stage.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

using namespace sketchanim;

TEST(Stage, NamesAreUniqueAndRoundTrip) {
  std::set<std::string> names;
  for (Stage s : kStages) {
    std::string n(stageName(s));
    EXPECT_FALSE(n.empty());
    EXPECT_TRUE(names.insert(n).second) << n;
    ASSERT_TRUE(stageFromName(n).has_value()) << n;
    EXPECT_EQ(*stageFromName(n), s);
    EXPECT_FALSE(stageLabel(s).empty());
  }
  EXPECT_FALSE(stageFromName("segment").has_value());
  EXPECT_FALSE(stageFromName("").has_value());
}
