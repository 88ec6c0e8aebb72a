#pragma once
// The project's JSON files on disk: skeletons and tracks, read with the
// validation of core/ (parseSkeletonJson, parseTracksJson) and written
// atomically (AtomicOutput: a temporary beside the target, renamed over it).
#include <string>

#include "sketchanim/core/skeleton.h"
#include "sketchanim/core/tracks.h"

namespace sketchanim {

/// Reads and validates a skeleton file (at most 16 MiB). Throws InputError naming the file.
Skeleton readSkeleton(const std::string& path);
/// Writes the skeleton atomically. Throws InputError on failure.
void writeSkeleton(const std::string& path, const Skeleton& s);

/// Reads and validates a tracks file. Throws InputError naming the file.
Tracks readTracks(const std::string& path);
/// Writes the tracks atomically. Throws InputError on failure.
void writeTracks(const std::string& path, const Tracks& t);

}  // namespace sketchanim
