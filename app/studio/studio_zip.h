// A minimal ZIP writer for the studio's frames.zip: entries stored without
// compression (PNG is already compressed), CRC-32, local headers, central
// directory, end record. Deterministic: fixed timestamps (1980-01-01 00:00).
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace sketchanim::app::studio {

struct ZipEntry {
  std::string name;  ///< name inside the archive (ASCII, '/' separated)
  std::string path;  ///< file to store
};

/// Writes a stored (uncompressed) ZIP of the files atomically. Throws
/// InputError naming the file on a read or write failure, or when the
/// archive would need ZIP64 (> 65535 entries or > 4 GB).
void writeStoredZip(const std::string& zipPath, const std::vector<ZipEntry>& entries);

}  // namespace sketchanim::app::studio
