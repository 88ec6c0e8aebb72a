// The studio's job kinds, job states and video states by name
// (studio/studio_enums.h): every member's name is the string of
// docs/studio-api.md and parses back to it; other strings are no member.
#include <gtest/gtest.h>

#include <array>
#include <string_view>

#include "studio/studio_enums.h"

using namespace sketchanim::app::studio;

namespace {

/// Member i of `all` is named names[i], and that name parses back to it.
template <class E, std::size_t N, class Name, class Parse>
void expectNamesRoundTrip(const std::array<E, N>& all, Name name, Parse parse,
                          const std::array<std::string_view, N>& names) {
  for (std::size_t i = 0; i < N; ++i) {
    EXPECT_EQ(name(all[i]), names[i]);
    ASSERT_TRUE(parse(names[i]).has_value()) << names[i];
    EXPECT_EQ(*parse(names[i]), all[i]) << names[i];
  }
}

}  // namespace

TEST(StudioEnums, JobKindNamesRoundTrip) {
  expectNamesRoundTrip(kJobKinds, jobKindName, jobKindFromName, {"frames", "map", "animate"});
  for (std::string_view other : {"", "Map", "convert", "frames "}) EXPECT_FALSE(jobKindFromName(other)) << other;
}

TEST(StudioEnums, JobStateNamesRoundTrip) {
  expectNamesRoundTrip(kJobStates, jobStateName, jobStateFromName, {"queued", "running", "done", "failed"});
  for (std::string_view other : {"", "ready", "Done", "cancelled"}) EXPECT_FALSE(jobStateFromName(other)) << other;
}

TEST(StudioEnums, VideoStateNamesRoundTrip) {
  expectNamesRoundTrip(kVideoStates, videoStateName, videoStateFromName,
                       {"none", "queued", "running", "ready", "failed"});
  for (std::string_view other : {"", "done", "Ready"}) EXPECT_FALSE(videoStateFromName(other)) << other;
}

// The names are usable at compile time, as core/stage.h's are.
static_assert(jobKindFromName(jobKindName(JobKind::Animate)) == JobKind::Animate);
static_assert(jobStateFromName("running") == JobState::Running);
static_assert(videoStateFromName("ready") == VideoState::Ready);
