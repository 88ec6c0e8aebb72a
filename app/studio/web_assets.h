// The studio's page (web/: HTML, script, styles, icons), compiled into the
// binary by cmake/embed_web.cmake so `sketchanim serve` needs no other files.
#pragma once
#include <string_view>
#include <vector>

namespace sketchanim::app {

struct WebAsset {
  std::string_view path;  ///< URL path, e.g. "/index.html", "/app.js"
  std::string_view data;  ///< the file's bytes
};

/// Every file under web/, by URL path.
const std::vector<WebAsset>& webAssets();

}  // namespace sketchanim::app
