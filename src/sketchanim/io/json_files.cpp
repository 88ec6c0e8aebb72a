#include "sketchanim/io/json_files.h"

#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"

namespace sketchanim {

namespace {

bool blank(const std::string& text) { return text.find_first_not_of(" \t\r\n") == std::string::npos; }

}  // namespace

Skeleton readSkeleton(const std::string& path) {
  std::string text = readTextFile(path, 16u << 20);
  if (blank(text)) throw inputError(path, "file is empty");
  return parseSkeletonJson(text, path);
}

void writeSkeleton(const std::string& path, const Skeleton& s) { writeTextFileAtomic(path, skeletonToJson(s)); }

Tracks readTracks(const std::string& path) {
  std::string text = readTextFile(path);
  if (blank(text)) throw inputError(path, "file is empty");
  return parseTracksJson(text, path);
}

void writeTracks(const std::string& path, const Tracks& t) { writeTextFileAtomic(path, tracksToJson(t)); }

}  // namespace sketchanim
