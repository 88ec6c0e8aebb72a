#include "studio/studio_zip.h"

#include <array>
#include <fstream>
#include <iterator>

#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"

namespace sketchanim::app::studio {

namespace {


void put16(std::string& out, std::uint32_t v) {
  out.push_back(static_cast<char>(v & 0xff));
  out.push_back(static_cast<char>((v >> 8) & 0xff));
}
void put32(std::string& out, std::uint32_t v) {
  put16(out, v & 0xffff);
  put16(out, v >> 16);
}

constexpr std::uint32_t kDosTime = 0;                        // 00:00:00
constexpr std::uint32_t kDosDate = (0u << 9) | (1u << 5) | 1u;  // 1980-01-01

}  // namespace


void writeStoredZip(const std::string& zipPath, const std::vector<ZipEntry>& entries) {
  if (entries.size() > 0xffff) throw inputError(zipPath, "too many files for a ZIP without ZIP64");
  AtomicOutput out(zipPath);
  std::ofstream f(out.tempPath(), std::ios::binary | std::ios::trunc);
  if (!f) throw inputError(zipPath, "cannot create the file");
  std::string central;
  std::uint64_t offset = 0;
  for (const auto& e : entries) {
    std::ifstream in(e.path, std::ios::binary);
    if (!in) throw inputError(e.path, "cannot read the file");
    std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (offset + data.size() + 30 + e.name.size() > 0xffffffffull)
      throw inputError(zipPath, "the archive would be larger than 4 GB (ZIP64 is not supported)");
    const std::uint32_t crc = crc32(data.data(), data.size());
    const auto size = static_cast<std::uint32_t>(data.size());
    std::string local;
    put32(local, 0x04034b50);
    put16(local, 10);  // version needed: 1.0 (stored)
    put16(local, 0);   // flags
    put16(local, 0);   // method: stored
    put16(local, kDosTime);
    put16(local, kDosDate);
    put32(local, crc);
    put32(local, size);
    put32(local, size);
    put16(local, static_cast<std::uint32_t>(e.name.size()));
    put16(local, 0);  // extra length
    local += e.name;
    f.write(local.data(), static_cast<std::streamsize>(local.size()));
    f.write(data.data(), static_cast<std::streamsize>(data.size()));

    put32(central, 0x02014b50);
    put16(central, (3u << 8) | 20u);  // made by: Unix, spec 2.0
    put16(central, 10);
    put16(central, 0);
    put16(central, 0);
    put16(central, kDosTime);
    put16(central, kDosDate);
    put32(central, crc);
    put32(central, size);
    put32(central, size);
    put16(central, static_cast<std::uint32_t>(e.name.size()));
    put16(central, 0);  // extra
    put16(central, 0);  // comment
    put16(central, 0);  // disk
    put16(central, 0);  // internal attributes
    put32(central, 0100644u << 16);  // external: regular file, rw-r--r--
    put32(central, static_cast<std::uint32_t>(offset));
    central += e.name;
    offset += local.size() + data.size();
  }
  if (offset + central.size() > 0xffffffffull)
    throw inputError(zipPath, "the archive would be larger than 4 GB (ZIP64 is not supported)");
  std::string end;
  put32(end, 0x06054b50);
  put16(end, 0);
  put16(end, 0);
  put16(end, static_cast<std::uint32_t>(entries.size()));
  put16(end, static_cast<std::uint32_t>(entries.size()));
  put32(end, static_cast<std::uint32_t>(central.size()));
  put32(end, static_cast<std::uint32_t>(offset));
  put16(end, 0);  // comment length
  f.write(central.data(), static_cast<std::streamsize>(central.size()));
  f.write(end.data(), static_cast<std::streamsize>(end.size()));
  f.close();
  if (!f) throw inputError(zipPath, "write failed (disk full?)");
  out.commit();
}

}  // namespace sketchanim::app::studio
