// JSON inputs: nesting is bounded before any parser or recursive walk sees
// the text (a 200 KB document nested 100,000 deep is one clear error).
#include "sketchanim/core/json_input.h"

#include <gtest/gtest.h>

#include <string>

#include "sketchanim/core/skeleton.h"
#include "sketchanim/core/tracks.h"

namespace sketchanim {
namespace {

std::string nested(int depth, char open = '[', char close = ']') {
  return std::string(depth, open) + std::string(depth, close);
}

TEST(JsonNesting, AtTheLimitIsAcceptedOneDeeperIsNot) {
  EXPECT_EQ(jsonNestingProblem(nested(kMaxJsonDepth)), "");
  EXPECT_EQ(jsonNestingProblem(nested(kMaxJsonDepth + 1)), "nested deeper than 64 levels");
  EXPECT_EQ(jsonNestingProblem(nested(3), 3), "");
  EXPECT_NE(jsonNestingProblem(nested(4), 3), "");
  // Objects count like arrays, mixed too.
  std::string mixed;
  for (int i = 0; i < 40; ++i) mixed += "{\"a\":[";
  EXPECT_NE(jsonNestingProblem(mixed), "");
}

TEST(JsonNesting, BracketsInStringsDoNotCount) {
  const std::string deepInString = "{\"name\": \"" + std::string(1000, '[') + "\\\"" + std::string(1000, '{') + "\"}";
  EXPECT_EQ(jsonNestingProblem(deepInString), "");
  // An escaped backslash ends before the closing quote; the brackets after it count.
  const std::string afterEscape = "[\"\\\\\"" + nested(70) + "]";
  EXPECT_NE(jsonNestingProblem(afterEscape), "");
}

TEST(JsonNesting, ADeepSkeletonOrTracksFileIsOneErrorNamingTheFile) {
  const std::string deep = "{\"joints\": " + nested(100000) + "}";
  for (auto parse : {+[](const std::string& t) { (void)parseSkeletonJson(t, "k.json"); },
                     +[](const std::string& t) { (void)parseTracksJson(t, "k.json"); }}) {
    try {
      parse(deep);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), "k.json: not valid JSON (nested deeper than 64 levels)");
    }
  }
}

}  // namespace
}  // namespace sketchanim
