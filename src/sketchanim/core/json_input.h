// Internal: parsing a JSON input file with errors that name the file.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "sketchanim/core/error.h"

namespace sketchanim::detail {

/// Parses text as JSON, then builds a T with fromJson(doc). A syntax error or
/// an InputError thrown by fromJson becomes InputError("<source>: <problem>").
template <typename FromJson>
auto parseJsonInput(const std::string& text, const std::string& source, FromJson fromJson) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // nlohmann's message without its "[json.exception.parse_error.101] " prefix.
    std::string m = e.what();
    if (auto close = m.find("] "); m.rfind("[json.exception.", 0) == 0 && close != std::string::npos)
      m = m.substr(close + 2);
    throw inputError(source, "not valid JSON (" + m + ")");
  }
  try {
    return fromJson(doc);
  } catch (const InputError& e) {
    throw inputError(source, e.what());
  }
}

}  // namespace sketchanim::detail
