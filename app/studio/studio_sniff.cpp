#include "studio/studio_sniff.h"

namespace sketchanim::app::studio {

namespace {
bool startsWith(std::string_view s, std::string_view prefix, std::size_t at = 0) {
  return s.size() >= at + prefix.size() && s.compare(at, prefix.size(), prefix) == 0;
}
}  // namespace

std::string sniffImage(std::string_view h) {
  if (startsWith(h, "\x89PNG\r\n\x1a\n")) return "png";
  if (startsWith(h, "\xff\xd8\xff")) return "jpeg";
  if (startsWith(h, "BM") && h.size() >= 26) return "bmp";
  if (startsWith(h, "RIFF") && startsWith(h, "WEBP", 8)) return "webp";
  if (startsWith(h, "GIF87a") || startsWith(h, "GIF89a")) return "gif";
  return "";
}

std::string sniffVideo(std::string_view h) {
  if (startsWith(h, "ftyp", 4)) return startsWith(h, "qt  ", 8) ? "mov" : "mp4";
  if (startsWith(h, "\x1a\x45\xdf\xa3")) {
    // The EBML header (a few dozen bytes) holds the DocType string.
    std::string_view ebml = h.substr(0, 64);
    return ebml.find("webm") != std::string_view::npos ? "webm" : "mkv";
  }
  if (startsWith(h, "RIFF") && startsWith(h, "AVI ", 8)) return "avi";
  if (startsWith(h, "GIF87a") || startsWith(h, "GIF89a")) return "gif";
  return "";
}

}  // namespace sketchanim::app::studio
