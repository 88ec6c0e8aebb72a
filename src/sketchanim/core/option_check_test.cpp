// Tests of the one message an Options::check() gives.
#include <gtest/gtest.h>

#include <stdexcept>

#include "sketchanim/core/option_check.h"

namespace sketchanim {
namespace {

TEST(OptionCheck, MessageNamesTheOptionsTheFieldAndTheValue) {
  try {
    throwBadOption("MeshOptions", "spacingFactor", -1, "in (0, 100]");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "MeshOptions::spacingFactor must be in (0, 100] (got -1)");
  }
  EXPECT_THROW(throwBadOption("X", "y", 0.125, "> 1"), std::invalid_argument);
}

}  // namespace
}  // namespace sketchanim
