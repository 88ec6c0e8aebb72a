// Fuzz target: tracks JSON parser. Anything accepted must satisfy
// tracksProblem() and round-trip through tracksToJson.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "sketchanim/core/error.h"
#include "sketchanim/core/tracks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sketchanim;
  std::string text(reinterpret_cast<const char*>(data), size);
  Tracks t;
  try {
    t = parseTracksJson(text, "fuzz.json");
  } catch (const InputError&) {
    return 0;
  }
  if (!tracksProblem(t).empty()) std::abort();
  Tracks again = parseTracksJson(tracksToJson(t), "roundtrip.json");
  if (again.frameCount() != t.frameCount() || again.joints != t.joints || again.visible != t.visible) std::abort();
  return 0;
}
