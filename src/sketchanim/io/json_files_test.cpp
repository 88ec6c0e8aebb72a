#include "sketchanim/io/json_files.h"

#include <gtest/gtest.h>

#include "sketchanim/core/error.h"
#include "test_util.h"

using namespace sketchanim;

namespace {

Skeleton makeSkeleton(const std::vector<std::pair<double, double>>& joints, const std::vector<std::pair<int, int>>& bones) {
  Skeleton s;
  s.joints.resize(static_cast<Eigen::Index>(joints.size()), 2);
  for (std::size_t j = 0; j < joints.size(); ++j) s.joints.row(static_cast<Eigen::Index>(j)) << joints[j].first, joints[j].second;
  s.bones.resize(static_cast<Eigen::Index>(bones.size()), 2);
  for (std::size_t b = 0; b < bones.size(); ++b) s.bones.row(static_cast<Eigen::Index>(b)) << bones[b].first, bones[b].second;
  return s;
}

Tracks makeTracks(int frames, int joints) {
  Tracks t;
  t.width = 320;
  t.height = 240;
  t.fps = 12.5;
  for (int j = 0; j < joints; ++j) t.joints.push_back("j" + std::to_string(j));
  for (int f = 0; f < frames; ++f) {
    t.positions.push_back(Eigen::MatrixX2d::Constant(joints, 2, 10.0 + f));
    t.visible.push_back(std::vector<bool>(joints, true));
  }
  return t;
}

}  // namespace

TEST(SkeletonFile, WriteAndReadFile) {
  auto dir = sketchanim::testing::freshTempDir();
  Skeleton s = makeSkeleton({{1, 2}, {3, 4}}, {{0, 1}});
  writeSkeleton((dir / "k.json").string(), s);
  EXPECT_EQ(sketchanim::testing::listDir(dir), std::vector<std::string>{"k.json"});  // no temporary left
  EXPECT_EQ(readSkeleton((dir / "k.json").string()).joints, s.joints);
}

TEST(SkeletonFile, ReadMissingFileNamesIt) {
  try {
    readSkeleton("/nonexistent/k.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/k.json: file not found");
  }
}

TEST(TracksFile, WriteIsAtomic) {
  auto dir = sketchanim::testing::freshTempDir();
  writeTracks((dir / "t.json").string(), makeTracks(3, 2));
  EXPECT_EQ(sketchanim::testing::listDir(dir), std::vector<std::string>{"t.json"});
  EXPECT_EQ(readTracks((dir / "t.json").string()).frameCount(), 3);
  EXPECT_THROW(writeTracks((dir / "missing" / "t.json").string(), makeTracks(1, 1)), InputError);
}
