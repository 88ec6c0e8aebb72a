#include "sketchanim/core/tracks.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "sketchanim/core/error.h"
#include "sketchanim/core/json_input.h"

namespace sketchanim {
using nlohmann::json;


std::string tracksProblem(const Tracks& t) {
  if (t.width <= 0 || t.height <= 0) return "video width and height must be positive";
  if (!(t.fps > 0) || !std::isfinite(t.fps)) return "video fps must be a positive number";
  const int nj = t.jointCount();
  if (nj < 1) return "has no joints";
  if (t.frameCount() < 1) return "has no frames";
  if (static_cast<int>(t.visible.size()) != t.frameCount())
    return "has " + std::to_string(t.visible.size()) + " visibility entries for " +
           std::to_string(t.frameCount()) + " frames";
  for (int f = 0; f < t.frameCount(); ++f) {
    if (t.positions[f].rows() != nj)
      return "frame " + std::to_string(f) + " has " + std::to_string(t.positions[f].rows()) +
             " positions, expected " + std::to_string(nj);
    if (static_cast<int>(t.visible[f].size()) != nj)
      return "frame " + std::to_string(f) + " has " + std::to_string(t.visible[f].size()) +
             " visibility flags, expected " + std::to_string(nj);
    for (int j = 0; j < nj; ++j)
      if (!std::isfinite(t.positions[f](j, 0)) || !std::isfinite(t.positions[f](j, 1)))
        return "frame " + std::to_string(f) + " joint " + std::to_string(j) +
               " has a position that is not a finite number";
  }
  return "";
}

namespace {

Tracks tracksFromJson(const json& doc) {
  if (!doc.is_object()) throw InputError("is not a JSON object with \"video\", \"joints\", \"positions\"");
  Tracks t;
  auto vit = doc.find("video");
  if (vit == doc.end() || !vit->is_object()) throw InputError("has no \"video\" object");
  auto num = [&](const char* key) {
    auto it = vit->find(key);
    if (it == vit->end() || !it->is_number()) throw InputError(std::string("\"video\" has no number \"") + key + "\"");
    return it->get<double>();
  };
  double w = num("width"), h = num("height"), frames = num("frames");
  t.fps = num("fps");
  if (!(w >= 1 && w <= 1e6 && h >= 1 && h <= 1e6)) throw InputError("\"video\" width/height out of range");
  t.width = static_cast<int>(w);
  t.height = static_cast<int>(h);
  auto jit = doc.find("joints");
  if (jit == doc.end() || !jit->is_array()) throw InputError("has no \"joints\" list of names");
  for (const auto& n : *jit) {
    if (!n.is_string()) throw InputError("\"joints\" must be a list of names");
    t.joints.push_back(n.get<std::string>());
  }
  const std::size_t nj = t.joints.size();
  auto pit = doc.find("positions");
  if (pit == doc.end() || !pit->is_array()) throw InputError("has no \"positions\" list");
  if (!(frames >= 0 && frames <= 1e7) || static_cast<std::size_t>(frames) != pit->size())
    throw InputError("\"video\" says " + std::to_string(static_cast<long long>(frames)) + " frames but \"positions\" has " +
                     std::to_string(pit->size()));
  int f = 0;
  for (const auto& frame : *pit) {
    std::string where = "positions frame " + std::to_string(f);
    if (!frame.is_array() || frame.size() != nj)
      throw InputError(where + " does not have " + std::to_string(nj) + " [x, y] entries");
    Eigen::MatrixX2d p(static_cast<int>(nj), 2);
    for (std::size_t j = 0; j < nj; ++j) {
      const auto& xy = frame[j];
      if (!xy.is_array() || xy.size() != 2 || !xy[0].is_number() || !xy[1].is_number())
        throw InputError(where + " joint " + std::to_string(j) + " is not an [x, y] pair of numbers");
      p(static_cast<int>(j), 0) = xy[0].get<double>();
      p(static_cast<int>(j), 1) = xy[1].get<double>();
    }
    t.positions.push_back(std::move(p));
    ++f;
  }
  auto visIt = doc.find("visible");
  if (visIt == doc.end() || !visIt->is_array()) throw InputError("has no \"visible\" list");
  f = 0;
  for (const auto& frame : *visIt) {
    std::string where = "visible frame " + std::to_string(f);
    if (!frame.is_array() || frame.size() != nj)
      throw InputError(where + " does not have " + std::to_string(nj) + " flags");
    std::vector<bool> v(nj);
    for (std::size_t j = 0; j < nj; ++j) {
      if (!frame[j].is_boolean()) throw InputError(where + " joint " + std::to_string(j) + " is not true/false");
      v[j] = frame[j].get<bool>();
    }
    t.visible.push_back(std::move(v));
    ++f;
  }
  if (std::string p = tracksProblem(t); !p.empty()) throw InputError(p);
  return t;
}

}  // namespace

Tracks parseTracksJson(const std::string& text, const std::string& source) {
  return detail::parseJsonInput(text, source, tracksFromJson);
}

std::string tracksToJson(const Tracks& t) {
  // Written by hand: one line per frame keeps large files readable and fast.
  std::string out;
  out.reserve(64 + t.frameCount() * t.jointCount() * 40);
  json video = {{"width", t.width}, {"height", t.height}, {"fps", t.fps}, {"frames", t.frameCount()}};
  out += "{\"video\": " + video.dump() + ",\n \"joints\": " + json(t.joints).dump() + ",\n \"positions\": [";
  char buf[80];
  for (int f = 0; f < t.frameCount(); ++f) {
    out += f ? ",\n  [" : "\n  [";
    for (int j = 0; j < t.jointCount(); ++j) {
      std::snprintf(buf, sizeof buf, "%s[%.17g, %.17g]", j ? ", " : "", t.positions[f](j, 0),
                    t.positions[f](j, 1));
      out += buf;
    }
    out += "]";
  }
  out += "],\n \"visible\": [";
  for (int f = 0; f < t.frameCount(); ++f) {
    out += f ? ",\n  [" : "\n  [";
    for (int j = 0; j < t.jointCount(); ++j) {
      if (j) out += ", ";
      out += t.visible[f][j] ? "true" : "false";
    }
    out += "]";
  }
  out += "]}\n";
  return out;
}

}  // namespace sketchanim
