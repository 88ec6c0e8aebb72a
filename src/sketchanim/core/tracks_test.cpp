#include "sketchanim/core/tracks.h"

#include <gtest/gtest.h>

#include "sketchanim/core/error.h"
#include "test_util.h"

using namespace sketchanim;

namespace {

Tracks makeTracks(int frames, int joints) {
  Tracks t;
  t.width = 320;
  t.height = 240;
  t.fps = 12.5;
  for (int j = 0; j < joints; ++j) t.joints.push_back("j" + std::to_string(j));
  for (int f = 0; f < frames; ++f) {
    Eigen::MatrixX2d p(joints, 2);
    for (int j = 0; j < joints; ++j) p.row(j) << 10.0 + f * 0.1 + j / 3.0, 20.0 + j * 1e-9;
    t.positions.push_back(p);
    std::vector<bool> v(joints, true);
    v[f % joints] = (f % 3 != 0);
    t.visible.push_back(v);
  }
  return t;
}

std::string parseError(const std::string& text) {
  try {
    parseTracksJson(text, "tracks.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Tracks, RoundTripIsExact) {
  Tracks t = makeTracks(7, 3);
  Tracks r = parseTracksJson(tracksToJson(t), "t.json");
  EXPECT_EQ(r.width, 320);
  EXPECT_EQ(r.height, 240);
  EXPECT_EQ(r.fps, 12.5);
  EXPECT_EQ(r.joints, t.joints);
  ASSERT_EQ(r.frameCount(), 7);
  for (int f = 0; f < 7; ++f) {
    EXPECT_EQ(r.positions[f], t.positions[f]);
    EXPECT_EQ(r.visible[f], t.visible[f]);
  }
  EXPECT_EQ(tracksToJson(r), tracksToJson(t));
}

TEST(Tracks, ParsesTheArchitectureExample) {
  Tracks t = parseTracksJson(R"({"video": {"width": 512, "height": 512, "fps": 10.0, "frames": 2},
    "joints": ["neck", "head"],
    "positions": [[[135.0, 108.0], [135.0, 75.0]], [[136.0, 108.0], [135.5, 75.0]]],
    "visible": [[true, true], [true, false]]})",
                             "t.json");
  EXPECT_EQ(t.frameCount(), 2);
  EXPECT_FALSE(t.visible[1][1]);
  EXPECT_DOUBLE_EQ(t.positions[1](1, 0), 135.5);
}

TEST(Tracks, RefusesBrokenFiles) {
  const std::string video = R"("video": {"width": 10, "height": 10, "fps": 5, "frames": 1})";
  struct Case {
    std::string json, expect;
  } cases[] = {
      {"nope", "not valid JSON"},
      {"{}", "no \"video\""},
      {R"({"video": {"width": 10, "height": 10, "fps": 5, "frames": 2}, "joints": ["a"],
          "positions": [[[1, 2]]], "visible": [[true]]})",
       "says 2 frames but \"positions\" has 1"},
      {"{" + video + R"(, "joints": ["a", "b"], "positions": [[[1, 2]]], "visible": [[true]]})",
       "positions frame 0 does not have 2"},
      {"{" + video + R"(, "joints": ["a"], "positions": [[[1, 2]]], "visible": [[true, true]]})",
       "visible frame 0 does not have 1 flags"},
      {"{" + video + R"(, "joints": ["a"], "positions": [[[1, "x"]]], "visible": [[true]]})",
       "joint 0 is not an [x, y] pair"},
      {"{" + video + R"(, "joints": ["a"], "positions": [[[1, 2]]], "visible": [[1]]})",
       "is not true/false"},
      {"{" + video + R"(, "joints": ["a"], "positions": [[[1, 2]]]})", "no \"visible\""},
      {"{" + video + R"(, "joints": [], "positions": [[]], "visible": [[]]})", "has no joints"},
      {R"({"video": {"width": 10, "height": 10, "fps": 0, "frames": 1}, "joints": ["a"],
          "positions": [[[1, 2]]], "visible": [[true]]})",
       "fps must be a positive number"},
      {"{" + video + R"(, "joints": ["a"], "positions": [[[1, 1e999]]], "visible": [[true]]})",
       "number overflow"},
  };
  for (const auto& c : cases) {
    std::string msg = parseError(c.json);
    EXPECT_NE(msg.find(c.expect), std::string::npos) << "got: " << msg << "\nfor: " << c.json;
    EXPECT_EQ(msg.rfind("tracks.json: ", 0), 0u) << msg;
  }
}

TEST(Tracks, NonFinitePositionIsAProblem) {
  Tracks t = makeTracks(2, 2);
  t.positions[1](0, 1) = std::nan("");
  EXPECT_EQ(tracksProblem(t), "frame 1 joint 0 has a position that is not a finite number");
}
