// Fuzz target: skeleton JSON parser + validator + tree utilities. Anything
// accepted must be a valid tree whose JSON round-trips exactly.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "sketchanim/core/error.h"
#include "sketchanim/core/skeleton.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sketchanim;
  std::string text(reinterpret_cast<const char*>(data), size);
  Skeleton s;
  try {
    s = parseSkeletonJson(text, "fuzz.json");
  } catch (const InputError&) {
    return 0;
  }
  if (!skeletonProblem(s).empty()) std::abort();  // accepted but invalid
  int root = chooseRoot(s);
  if (root < 0 || root >= s.jointCount()) std::abort();
  TreeOrder t = bfsOrder(s, root);
  if (static_cast<int>(t.order.size()) != s.jointCount()) std::abort();
  (void)jointOutsideImage(s, 64, 64);
  Skeleton again = parseSkeletonJson(skeletonToJson(s), "roundtrip.json");
  if (again.names != s.names || again.joints != s.joints || again.bones != s.bones) std::abort();
  return 0;
}
