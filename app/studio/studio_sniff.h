// The studio's content sniffing: what an uploaded file is, from its first
// bytes (magic numbers), never from a name the client sends.
#pragma once
#include <string>
#include <string_view>

namespace sketchanim::app::studio {

/// "png", "jpeg", "bmp", "webp", "gif", or "" for anything else.
std::string sniffImage(std::string_view head);

/// "mp4", "mov" (ISO BMFF ftyp box; brand "qt  " is MOV), "webm", "mkv"
/// (EBML 1A 45 DF A3; "webm" when its DocType says so), "avi" (RIFF....AVI ),
/// "gif", or "" for anything else.
std::string sniffVideo(std::string_view head);

}  // namespace sketchanim::app::studio
