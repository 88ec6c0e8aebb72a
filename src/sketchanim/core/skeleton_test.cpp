#include "sketchanim/core/skeleton.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sketchanim/core/error.h"
#include "test_util.h"

using namespace sketchanim;

namespace {

Skeleton makeSkeleton(const std::vector<std::pair<double, double>>& pts,
                      const std::vector<std::pair<int, int>>& bones) {
  Skeleton s;
  s.joints.resize(static_cast<int>(pts.size()), 2);
  for (int i = 0; i < static_cast<int>(pts.size()); ++i) {
    s.joints(i, 0) = pts[i].first;
    s.joints(i, 1) = pts[i].second;
    s.names.push_back("j" + std::to_string(i));
  }
  s.bones.resize(static_cast<int>(bones.size()), 2);
  for (int b = 0; b < static_cast<int>(bones.size()); ++b) {
    s.bones(b, 0) = bones[b].first;
    s.bones(b, 1) = bones[b].second;
  }
  return s;
}

std::string parseError(const std::string& text) {
  try {
    parseSkeletonJson(text, "skeleton.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// Each malformed file is refused with its own message naming the rule and the part at fault.
struct Malformed {
  const char* json;
  const char* expect;  // substring of the message
};

class MalformedSkeleton : public ::testing::TestWithParam<Malformed> {};

TEST_P(MalformedSkeleton, RefusedWithItsOwnMessage) {
  std::string msg = parseError(GetParam().json);
  ASSERT_FALSE(msg.empty()) << "accepted: " << GetParam().json;
  EXPECT_EQ(msg.rfind("skeleton.json: ", 0), 0u) << msg;
  EXPECT_NE(msg.find(GetParam().expect), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "message must be one line: " << msg;
}

#define J2 R"("joints":[{"x":1,"y":2},{"x":3,"y":4}])"
#define J3 R"("joints":[{"x":1,"y":2},{"x":3,"y":4},{"x":5,"y":6}])"
#define J4 R"("joints":[{"x":1,"y":2},{"x":3,"y":4},{"x":5,"y":6},{"x":7,"y":8}])"

INSTANTIATE_TEST_SUITE_P(
    Rules, MalformedSkeleton,
    ::testing::Values(
        Malformed{"", "not valid JSON"},
        Malformed{"{\"joints\": [", "not valid JSON"},
        Malformed{"[1, 2, 3]", "is not a JSON object"},
        Malformed{R"({"bones": [[0,1]]})", "has no \"joints\""},
        Malformed{R"({"joints": 5, "bones": [[0,1]]})", "\"joints\" is not a list"},
        Malformed{"{" J2 "}", "has no \"bones\""},
        Malformed{R"({"joints":[{"x":1,"y":2}], "bones":[]})", "at least 2 joints"},
        Malformed{R"({"joints":[{"x":1},{"x":3,"y":4}], "bones":[[0,1]]})", "joint 0 has no \"y\""},
        Malformed{R"({"joints":[{"x":"a","y":2},{"x":3,"y":4}], "bones":[[0,1]]})",
                  "joint 0 \"x\" is not a number"},
        Malformed{R"({"joints":[{"x":1,"y":2},{"x":1e400,"y":4}], "bones":[[0,1]]})",
                  "number overflow"},
        Malformed{"{" J2 R"(, "bones":[]})", "has no bones"},
        Malformed{"{" J2 R"(, "bones":[[0,5]]})", "bone 0 refers to joint 5, which does not exist"},
        Malformed{"{" J2 R"(, "bones":[[0,-1]]})", "bone 0 refers to joint -1"},
        Malformed{"{" J2 R"(, "bones":[[0]]})", "bone 0 is not a pair"},
        Malformed{"{" J2 R"(, "bones":[[0,1.5]]})", "bone 0 has an index that is not a whole number"},
        Malformed{"{" J3 R"(, "bones":[[0,1],[2,2]]})", "bone 1 (2-2) joins a joint to itself"},
        Malformed{"{" J3 R"(, "bones":[[0,1],[1,0]]})", "bone 1 (1-0) duplicates an earlier bone"},
        Malformed{"{" J3 R"(, "bones":[[0,1],[1,2],[2,0]]})", "bone 2 (2-0) closes a cycle"},
        Malformed{"{" J4 R"(, "bones":[[0,1],[2,3]]})", "joint 2 (j2) is not connected to joint 0"},
        Malformed{"{" J3 R"(, "bones":[[0,1]]})", "joint 2 (j2) is not connected"},
        Malformed{R"({"joints":[{"x":1,"y":2,"name":"a"},{"x":3,"y":4,"name":"a"}], "bones":[[0,1]]})",
                  "joint 1 (a) has the same name as an earlier joint"},
        Malformed{R"({"joints":[{"x":1,"y":2,"name":7},{"x":3,"y":4}], "bones":[[0,1]]})",
                  "joint 0 \"name\" is not a string"},
        Malformed{R"({"image":{"width":-5,"height":10},)" J2 R"(, "bones":[[0,1]]})",
                  "\"image\" \"width\" is out of range"},
        Malformed{R"({"joints":[{"x":1,"y":2,"depth":"far"},{"x":3,"y":4}], "bones":[[0,1]]})",
                  "joint 0 \"depth\" is not a number"},
        Malformed{R"({"joints":[3, 4], "bones":[[0,1]]})", "joint 0 is not an object"}));

TEST(Skeleton, ParsesTheArchitectureExample) {
  Skeleton s = parseSkeletonJson(
      R"({"image": {"width": 256, "height": 256},
          "joints": [{"name": "neck", "x": 135.0, "y": 108.0}, {"name": "head", "x": 135.0, "y": 75.0}],
          "bones": [[0, 1]], "extra": "ignored"})",
      "k.json");
  ASSERT_EQ(s.jointCount(), 2);
  EXPECT_EQ(s.names[1], "head");
  EXPECT_DOUBLE_EQ(s.joints(1, 1), 75.0);
  EXPECT_EQ(*s.imageWidth, 256);
  EXPECT_TRUE(s.depth.empty());
}

TEST(Skeleton, DefaultNamesAndOptionalImage) {
  Skeleton s = parseSkeletonJson("{" J2 R"(, "bones":[[1,0]]})", "k.json");
  EXPECT_EQ(s.names[0], "j0");
  EXPECT_EQ(s.names[1], "j1");
  EXPECT_FALSE(s.imageWidth.has_value());
}

TEST(Skeleton, JsonRoundTripIsExact) {
  Skeleton s = makeSkeleton({{0.1, 1.0 / 3.0}, {2e-7, 123456.789}, {5, 6}}, {{0, 1}, {1, 2}});
  s.names = {"a", "b b", "c\"quote"};
  s.imageWidth = 640;
  s.imageHeight = 480;
  s.depth = {std::nullopt, -2.5, std::nullopt};
  Skeleton r = parseSkeletonJson(skeletonToJson(s), "round.json");
  EXPECT_EQ(r.names, s.names);
  EXPECT_EQ(r.joints, s.joints);  // bit-exact
  EXPECT_EQ(r.bones, s.bones);
  EXPECT_EQ(*r.imageWidth, 640);
  ASSERT_EQ(r.depth.size(), 3u);
  EXPECT_FALSE(r.depth[0].has_value());
  EXPECT_DOUBLE_EQ(*r.depth[1], -2.5);
  EXPECT_EQ(skeletonToJson(r), skeletonToJson(s));
}

TEST(Skeleton, JointOutsideImage) {
  Skeleton s = makeSkeleton({{1, 2}, {300, 4}}, {{0, 1}});
  EXPECT_EQ(jointOutsideImage(s, 320, 240), "");
  EXPECT_NE(jointOutsideImage(s, 256, 256).find("joint 1 (j1) at (300, 4) is outside the 256x256 image"),
            std::string::npos);
}

// Root choice: the non-leaf minimising the summed path length to all leaves.
TEST(Root, ChainPicksTheMiddle) {
  // 0 - 1 - 2 - 3 - 4 with unit bones: sums are 4 at 1, 4 at 2, 4 at 3 (ends 0 and 4)...
  // every interior joint has sum 4, all degree 2 -> lowest index among ties: 1.
  Skeleton s = makeSkeleton({{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}}, {{0, 1}, {1, 2}, {2, 3}, {3, 4}});
  EXPECT_EQ(chooseRoot(s), 1);
  // Uneven lengths do not change a chain's sums either (always the total length):
  // the tie rule decides. A branch makes the difference:
  Skeleton t = makeSkeleton({{0, 0}, {1, 0}, {2, 0}, {3, 0}, {2, 1}}, {{0, 1}, {1, 2}, {2, 3}, {2, 4}});
  EXPECT_EQ(chooseRoot(t), 2);
}

TEST(Root, StarPicksTheCentre) {
  Skeleton s = makeSkeleton({{5, 5}, {0, 5}, {10, 5}, {5, 0}, {5, 10}, {9, 9}},
                            {{1, 0}, {0, 2}, {3, 0}, {0, 4}, {0, 5}});
  EXPECT_EQ(chooseRoot(s), 0);
}

TEST(Root, TwoJointsPickJointZero) {
  Skeleton s = makeSkeleton({{0, 0}, {10, 0}}, {{1, 0}});
  EXPECT_EQ(chooseRoot(s), 0);
}

TEST(Root, LowerSumWinsThenLowestIndex) {
  // 0 -1- 1 -1- 2 -1- 4 with leaf 3 on joint 1: sum(1) = 1 + 1 + 2 = 4 < sum(2) = 5.
  Skeleton s = makeSkeleton({{0, 0}, {1, 0}, {2, 0}, {1, 1}, {3, 0}}, {{0, 1}, {1, 2}, {1, 3}, {2, 4}});
  EXPECT_EQ(chooseRoot(s), 1);
  // A symmetric "H" (0-1, 1-2, 2-3, 1-4, 2-5, unit bones): joints 1 and 2 tie on sum
  // and on degree, so the lowest index wins.
  Skeleton h = makeSkeleton({{0, 0}, {1, 0}, {2, 0}, {3, 0}, {1, 1}, {2, 1}},
                            {{0, 1}, {1, 2}, {2, 3}, {1, 4}, {2, 5}});
  EXPECT_EQ(chooseRoot(h), 1);
}

TEST(Root, BipedPicksTheSpineJoint) {
  // 15-joint biped: head0 neck1 pelvis2 ls3 le4 lw5 rs6 re7 rw8 lh9 lk10 la11 rh12 rk13 ra14.
  Skeleton s = makeSkeleton({{135, 75},  {135, 108}, {135, 170}, {115, 112}, {95, 140},
                             {85, 170},  {155, 112}, {175, 140}, {185, 170}, {125, 175},
                             {122, 215}, {120, 255}, {145, 175}, {148, 215}, {150, 255}},
                            {{0, 1}, {1, 2}, {1, 3}, {3, 4}, {4, 5}, {1, 6}, {6, 7}, {7, 8},
                             {2, 9}, {9, 10}, {10, 11}, {2, 12}, {12, 13}, {13, 14}});
  int root = chooseRoot(s);
  EXPECT_TRUE(root == 1 || root == 2) << root;
  // Brute-force reference of the rule.
  auto adj = adjacency(s);
  auto sumToLeaves = [&](int c) {
    std::vector<double> d(15, -1);
    d[c] = 0;
    std::vector<int> st{c};
    while (!st.empty()) {
      int u = st.back();
      st.pop_back();
      for (auto [v, b] : adj[u])
        if (d[v] < 0) d[v] = d[u] + (s.joints.row(u) - s.joints.row(v)).norm(), st.push_back(v);
    }
    double sum = 0;
    for (int j = 0; j < 15; ++j)
      if (adj[j].size() == 1) { sum += d[j]; }
    return sum;
  };
  for (int j = 0; j < 15; ++j)
    if (adj[j].size() > 1) {
      EXPECT_LE(sumToLeaves(root), sumToLeaves(j) + 1e-9) << j;
    }
  EXPECT_EQ(root, 1);  // the neck: arms and head are closer to it than legs to the pelvis
}

TEST(Root, QuadrupedPicksTheBackJoint) {
  // head0 neck1 withers2 hips3 tail4 ; front legs from withers, hind legs from hips.
  Skeleton s = makeSkeleton(
      {{40, 40}, {60, 60}, {80, 70}, {160, 70}, {190, 60},   // 0-4
       {75, 100}, {75, 130}, {75, 160},                      // front left 5-7
       {90, 100}, {90, 130}, {90, 160},                      // front right 8-10
       {155, 100}, {155, 130}, {155, 160},                   // hind left 11-13
       {170, 100}, {170, 130}, {170, 160}},                  // hind right 14-16
      {{0, 1}, {1, 2}, {2, 3}, {3, 4}, {2, 5}, {5, 6}, {6, 7}, {2, 8}, {8, 9}, {9, 10},
       {3, 11}, {11, 12}, {12, 13}, {3, 14}, {14, 15}, {15, 16}});
  EXPECT_EQ(chooseRoot(s), 2);  // withers: head and front legs on its side, 4-way degree
}

TEST(Root, ExactTieGoesToHigherDegree) {
  // Between adjacent joints with different leaf counts a tree only ties through a
  // zero-length bone (legal in the format): joints 1 and 2 coincide, so their sums are
  // equal; joint 2 has degree 4 against joint 1's 3, and wins although its index is higher.
  Skeleton s = makeSkeleton({{0, 0}, {1, 0}, {1, 0}, {2, 0}, {2, 1}, {0, 1}, {2, -1}},
                            {{0, 1}, {1, 5}, {1, 2}, {2, 3}, {2, 4}, {2, 6}});
  // Joints 1 and 2 coincide: equal sums. Joint 2 has degree 4 > 3.
  EXPECT_EQ(chooseRoot(s), 2);
}

TEST(Bfs, OrderParentAndDepth) {
  Skeleton s = makeSkeleton({{0, 0}, {1, 0}, {2, 0}, {1, 1}, {3, 0}}, {{0, 1}, {1, 2}, {1, 3}, {2, 4}});
  TreeOrder t = bfsOrder(s, 1);
  EXPECT_EQ(t.order, (std::vector<int>{1, 0, 2, 3, 4}));
  EXPECT_EQ(t.parent, (std::vector<int>{1, -1, 1, 1, 2}));
  EXPECT_EQ(t.parentBone, (std::vector<int>{0, -1, 1, 2, 3}));
  EXPECT_EQ(t.depth, (std::vector<int>{1, 0, 1, 1, 2}));
}

TEST(Bfs, EveryJointAppearsOnceAndParentsComeFirst) {
  Skeleton s = makeSkeleton({{0, 0}, {1, 0}, {2, 0}, {3, 0}, {2, 1}, {2, 2}},
                            {{5, 4}, {4, 2}, {2, 1}, {1, 0}, {2, 3}});
  for (int root = 0; root < 6; ++root) {
    TreeOrder t = bfsOrder(s, root);
    ASSERT_EQ(t.order.size(), 6u);
    std::vector<int> pos(6, -1);
    for (int i = 0; i < 6; ++i) pos[t.order[i]] = i;
    for (int j = 0; j < 6; ++j) {
      ASSERT_GE(pos[j], 0);
      if (j != root) {
        EXPECT_LT(pos[t.parent[j]], pos[j]);
        EXPECT_EQ(t.depth[j], t.depth[t.parent[j]] + 1);
      }
    }
  }
}

TEST(Skeleton, NonFiniteCoordinateIsAProblem) {
  Skeleton s = makeSkeleton({{1, 2}, {3, 4}}, {{0, 1}});
  s.joints(1, 0) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(skeletonProblem(s), "joint 1 (j1) has a coordinate that is not a finite number");
  s.joints(1, 0) = std::nan("");
  EXPECT_EQ(skeletonProblem(s), "joint 1 (j1) has a coordinate that is not a finite number");
}
